//! `[clutch]`: the clutch definition, read into a [`ClutchSpec`] in SI units.

use super::reader::{Reader, nice};
use super::{ClutchSpec, schema};

/// The `[clutch]` section, read: the spec when every key is valid, and what the other
/// sections check against even when some clutch key is not.
pub(super) struct Clutch {
    /// The clutch, when every key is valid.
    pub spec: Option<ClutchSpec>,
    /// Slots per sector, 0 when the sprag count or the sectors are invalid.
    pub slots_per_sector: usize,
    /// The baseline axial cam-centre offset e_y0 (m), when valid: every Δ must stay below it.
    pub centre_offset_axial_m: Option<f64>,
}

impl Clutch {
    /// Reads `[clutch]` from the document root, recording every problem.
    pub(super) fn from_raw(r: &mut Reader, root: &toml::Table) -> Clutch {
        let empty = toml::Table::new();
        let clutch_t = r.table(root, "", "clutch", true).unwrap_or(&empty);
        r.check_keys("clutch", clutch_t, schema::CLUTCH);
        let sprag_count = r.count(clutch_t, "clutch", "sprag_count", 1, 200, true);
        let sectors = r.count(clutch_t, "clutch", "sectors", 1, 200, true);
        if let (Some(n), Some(s)) = (sprag_count, sectors)
            && n % s != 0
        {
            r.bad(
                "clutch.sectors",
                format!("{n} sprags cannot form {s} identical sectors ({s} does not divide {n})"),
            );
        }
        let deg = |r: &mut Reader, k: &str| {
            r.positive(clutch_t, "clutch", k, 90.0, true)
                .map(f64::to_radians)
        };
        let mm = |r: &mut Reader, k: &str| {
            r.positive(clutch_t, "clutch", k, 1000.0, true)
                .map(|v| v * 1e-3)
        };
        let sprag_width = mm(r, "sprag_width_mm");
        let v_lim = deg(r, "limit_inner_wedge_angle_deg");
        let w_lim = deg(r, "limit_outer_wedge_angle_deg");
        if let (Some(v), Some(w)) = (v_lim, w_lim)
            && w >= v
        {
            r.bad(
                "clutch.limit_outer_wedge_angle_deg",
                format!(
                    "the outer wedge angle W = {}° must be smaller than the inner one V = {}° (V − W = φ > 0 always)",
                    nice(w.to_degrees()),
                    nice(v.to_degrees())
                ),
            );
        }
        let strut = mm(r, "strut_length_mm");
        let ex = mm(r, "centre_offset_lateral_mm");
        let ey = mm(r, "centre_offset_axial_mm");
        let ft = r.positive(clutch_t, "clutch", "design_tangential_force_n", 1e7, true);
        let spec = match (
            sprag_count,
            sectors,
            sprag_width,
            v_lim,
            w_lim,
            strut,
            ex,
            ey,
            ft,
        ) {
            (
                Some(n),
                Some(s),
                Some(b),
                Some(v),
                Some(w),
                Some(l),
                Some(ex),
                Some(ey),
                Some(ft),
            ) => Some(ClutchSpec {
                sprag_count: n,
                sectors: s,
                sprag_width_m: b,
                limit_inner_wedge_angle_rad: v,
                limit_outer_wedge_angle_rad: w,
                strut_length_m: l,
                centre_offset_lateral_m: ex,
                centre_offset_axial_m: ey,
                design_tangential_force_n: ft,
            }),
            _ => None,
        };
        let slots_per_sector = match (sprag_count, sectors) {
            (Some(n), Some(s)) if s > 0 && n % s == 0 => n / s,
            _ => 0,
        };
        Clutch {
            spec,
            slots_per_sector,
            centre_offset_axial_m: ey,
        }
    }
}

/// Why a long sprag of difference `d_mm` cannot be built on the axial offset `ey_m`.
pub(super) fn cannot_build(d_mm: f64, ey_m: f64) -> String {
    format!(
        "Δ = {} mm is not below the axial cam-centre offset clutch.centre_offset_axial_mm = {} mm: \
         the long sprag's axial offset e_y0 − Δ would be ≤ 0, so the sprag cannot be built",
        nice(d_mm),
        nice(ey_m * 1e3)
    )
}
