//! A design to be checked: a slot assignment of sprag types, evaluated at a check torque.
//!
//! [`TypeCatalog`] holds the installed clutch and the per-type data that do not depend on
//! the design (limit torque arm, lift available, reference clearance, lift-off band, minimum
//! long count at the required engagement torque); build it once per study and share it across
//! designs. [`DesignContext`] is one design (type index per slot) at one check torque (e.g. the
//! peak dynamic torque the engine reports); its mixed load sharing is solved once, lazily, and
//! shared by the checks that need it.

use std::cell::OnceCell;

use model::geometry::SpragGeometry;
use model::liftoff::LiftoffBand;
use model::statics::{InstalledClutch, StaticsError};
use serde::{Deserialize, Serialize};

use crate::load_sharing::{self, LoadSharing, LoadSharingError, SolveStatus, SpragInSet};
use crate::long_count::{self, LongCountError};

/// Errors of the design checks.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ConstraintError {
    /// Statics error.
    #[error(transparent)]
    Statics(#[from] StaticsError),
    /// Load-sharing input or setup error.
    #[error(transparent)]
    LoadSharing(#[from] LoadSharingError),
    /// Long-count error.
    #[error(transparent)]
    LongCount(#[from] LongCountError),
    /// The load-sharing solver did not converge.
    #[error("load sharing did not converge: {0:?}")]
    NotSolved(SolveStatus),
    /// The design is malformed.
    #[error("bad design: {0}")]
    BadDesign(String),
}

/// Design-independent data of one sprag type.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TypeEntry {
    /// Its geometry.
    pub sprag: SpragGeometry,
    /// True for a long type (Δ > 0).
    pub is_long: bool,
    /// `tan V` at the limit attitude.
    pub tan_limit_inner_wedge_angle: f64,
    /// Lift available `H_lim − G` (m).
    pub lift_available_m: f64,
    /// Height at the reference common tilt (m).
    pub reference_height_m: f64,
    /// Steady lift-off band, on the engagement run's speed scale when the catalogue was
    /// built with one (see [`TypeCatalog::new`]).
    pub liftoff_band: LiftoffBand,
    /// Minimum long count at the clutch's required engagement torque (long types; `None` for
    /// the baseline, or when no count carries it).
    pub min_long_count: Option<usize>,
}

/// The installed clutch with the per-type data of the types a study uses.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TypeCatalog {
    clutch: InstalledClutch,
    types: Vec<TypeEntry>,
    run_critical_speed_rad_s: Option<f64>,
}

impl TypeCatalog {
    /// The engagement run's speed scale the lift-off bands are on, if any (see [`Self::new`]).
    pub fn run_critical_speed_rad_s(&self) -> Option<f64> {
        self.run_critical_speed_rad_s
    }

    /// Computes the per-type data (including the minimum long counts: a few load-sharing
    /// solves per long type). `run_critical_speed_rad_s`: the engagement run's speed scale
    /// (the baseline's critical speed at rest there); the lift-off bands, and so the wear
    /// check, are then on that scale.
    pub fn new(
        clutch: InstalledClutch,
        types: Vec<SpragGeometry>,
        run_critical_speed_rad_s: Option<f64>,
    ) -> Result<Self, ConstraintError> {
        if types.is_empty() {
            return Err(ConstraintError::BadDesign("the type list is empty".into()));
        }
        let t_req = clutch.params().load.required_engagement_torque_n_m;
        let mut entries = Vec::with_capacity(types.len());
        for sprag in types {
            let is_long = sprag.difference_m > 0.0;
            let w = sprag.wedge(sprag.limit_attitude());
            // The wear check's band, on the engagement run's speed scale when one is given
            // (the same scale the engine gates contact with), else on the lift-off model's.
            let lift = match run_critical_speed_rad_s {
                Some(w) => clutch
                    .liftoff()
                    .sprag_on_run_scale(&sprag, clutch.baseline(), w),
                None => clutch.liftoff().sprag(&sprag),
            };
            let band = lift.map_err(StaticsError::from)?.band(0.0);
            let min_long_count = if is_long {
                long_count::min_long_count(&clutch, &sprag, t_req)?
            } else {
                None
            };
            entries.push(TypeEntry {
                is_long,
                tan_limit_inner_wedge_angle: w.inner_wedge_angle_rad.tan(),
                lift_available_m: clutch.lift_available_m(&sprag),
                reference_height_m: clutch.height_at_reference_tilt_m(&sprag),
                liftoff_band: band,
                min_long_count,
                sprag,
            });
        }
        Ok(Self {
            clutch,
            types: entries,
            run_critical_speed_rad_s,
        })
    }

    /// The installed clutch.
    pub fn clutch(&self) -> &InstalledClutch {
        &self.clutch
    }

    /// The types, indexed as in the designs' slot lists.
    pub fn types(&self) -> &[TypeEntry] {
        &self.types
    }
}

/// One design (type index per slot) at one check torque.
#[derive(Debug)]
pub struct DesignContext<'a> {
    catalog: &'a TypeCatalog,
    slots: Vec<usize>,
    check_torque_n_m: f64,
    speed_rad_s: f64,
    sharing: OnceCell<Result<LoadSharing, ConstraintError>>,
}

impl<'a> DesignContext<'a> {
    /// A design: `slots[i]` is the type index of slot i (one per sprag); the lift, PCE and
    /// strength checks are done at `check_torque_n_m` (N·m), at the clutch's engagement speed.
    pub fn new(
        catalog: &'a TypeCatalog,
        slots: &[usize],
        check_torque_n_m: f64,
    ) -> Result<Self, ConstraintError> {
        let n = catalog.clutch.sprag_count();
        if slots.len() != n {
            return Err(ConstraintError::BadDesign(format!(
                "{} slots given, the clutch has {n} sprags",
                slots.len()
            )));
        }
        if let Some(bad) = slots.iter().find(|&&t| t >= catalog.types.len()) {
            return Err(ConstraintError::BadDesign(format!(
                "type index {bad} out of range (0..{})",
                catalog.types.len()
            )));
        }
        if !(check_torque_n_m.is_finite() && check_torque_n_m >= 0.0) {
            return Err(ConstraintError::BadDesign(format!(
                "check torque must be finite and not negative, got {check_torque_n_m}"
            )));
        }
        Ok(Self {
            catalog,
            slots: slots.to_vec(),
            check_torque_n_m,
            speed_rad_s: catalog.clutch.params().load.engagement_speed_rad_s,
            sharing: OnceCell::new(),
        })
    }

    /// Overrides the ring speed (rad/s) for the centrifugal take-up.
    pub fn with_speed(mut self, speed_rad_s: f64) -> Result<Self, ConstraintError> {
        if !(speed_rad_s.is_finite() && speed_rad_s >= 0.0) {
            return Err(ConstraintError::BadDesign(format!(
                "speed must be finite and not negative, got {speed_rad_s}"
            )));
        }
        self.speed_rad_s = speed_rad_s;
        self.sharing = OnceCell::new();
        Ok(self)
    }

    /// The catalog.
    pub fn catalog(&self) -> &TypeCatalog {
        self.catalog
    }

    /// The installed clutch.
    pub fn clutch(&self) -> &InstalledClutch {
        &self.catalog.clutch
    }

    /// Type index per slot.
    pub fn slots(&self) -> &[usize] {
        &self.slots
    }

    /// Check torque (N·m).
    pub fn check_torque_n_m(&self) -> f64 {
        self.check_torque_n_m
    }

    /// Ring speed (rad/s).
    pub fn speed_rad_s(&self) -> f64 {
        self.speed_rad_s
    }

    /// Net centrifugal take-up at the ring speed (m).
    pub fn centrifugal_take_up_m(&self) -> f64 {
        self.clutch()
            .chain()
            .centrifugal_take_up_m(self.speed_rad_s, self.speed_rad_s)
    }

    /// Type entry of slot i (`None` if there is no such slot).
    pub fn slot_type(&self, slot: usize) -> Option<&TypeEntry> {
        self.slots.get(slot).map(|&t| &self.catalog.types[t])
    }

    /// Sorted distinct type indices present.
    pub fn types_present(&self) -> Vec<usize> {
        let mut t = self.slots.clone();
        t.sort_unstable();
        t.dedup();
        t
    }

    /// Number of long sprags (Δ > 0) in the design.
    pub fn long_count(&self) -> usize {
        self.slots
            .iter()
            .filter(|&&t| self.catalog.types[t].is_long)
            .count()
    }

    /// The load-sharing set of the design (clearances relative to the tallest).
    pub fn sprag_set(&self) -> Vec<SpragInSet> {
        let sprags: Vec<&SpragGeometry> = self
            .slots
            .iter()
            .map(|&t| &self.catalog.types[t].sprag)
            .collect();
        load_sharing::set_for_sprags(self.clutch(), &sprags)
    }

    /// The mixed load sharing at the check torque (solved once).
    pub fn load_sharing(&self) -> Result<&LoadSharing, ConstraintError> {
        self.sharing
            .get_or_init(|| {
                let set = self.sprag_set();
                let r = load_sharing::solve(&set, self.check_torque_n_m, self.clutch().chain())?;
                if r.status.is_usable() {
                    Ok(r)
                } else {
                    Err(ConstraintError::NotSolved(r.status))
                }
            })
            .as_ref()
            .map_err(Clone::clone)
    }
}
