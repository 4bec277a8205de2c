//! A study written back as one self-contained TOML document ([`to_toml`]): SI values in the
//! file units of the schema, chosen so that loading the text gives back the same numbers bit
//! for bit, and included files merged in.

use model::params::WearScope;

use super::{Study, UncertaintySpec, acquisition_tag};

/// The file-unit value `v` with `forward(v) == x` (exactly) and the shortest decimal form,
/// searched within a few ulps of `guess`; `guess` itself when no such value is near.
///
/// This inverts the SI conversion of [`load`] bit for bit whenever `x` came from a file, so
/// that `load_str(&to_toml(s))` gives back exactly `s`.
fn unscale(x: f64, guess: f64, forward: impl Fn(f64) -> f64) -> f64 {
    if !guess.is_finite() {
        return guess;
    }
    let mut candidates = vec![guess];
    let (mut up, mut down) = (guess, guess);
    for _ in 0..8 {
        up = up.next_up();
        down = down.next_down();
        candidates.push(up);
        candidates.push(down);
    }
    candidates
        .into_iter()
        .filter(|&c| forward(c) == x)
        .min_by_key(|c| format!("{c}").len())
        .unwrap_or(guess)
}

fn to_mm(x: f64) -> toml::Value {
    toml::Value::Float(unscale(x, x * 1e3, |v| v * 1e-3))
}

fn to_deg(x: f64) -> toml::Value {
    toml::Value::Float(unscale(x, x.to_degrees(), f64::to_radians))
}

fn to_mpa(x: f64) -> toml::Value {
    toml::Value::Float(unscale(x, x / 1e6, |v| v * 1e6))
}

fn int(n: usize) -> toml::Value {
    toml::Value::Integer(i64::try_from(n).unwrap_or(i64::MAX))
}

fn strs(items: &[String]) -> toml::Value {
    toml::Value::Array(items.iter().cloned().map(toml::Value::String).collect())
}

fn ints(items: &[usize]) -> toml::Value {
    toml::Value::Array(items.iter().map(|&n| int(n)).collect())
}

/// The study as one self-contained TOML document (SI values written back in the file units of
/// the schema; included files merged in, so no `include`).
///
/// Round trip: for a study `s` that [`load`] accepted, `load_str(&to_toml(&s), path)` gives
/// a study equal to `s` in every field but `file`, `includes`, `key_lines` and `document`
/// (keys the study does not keep, such as `middle_segment_mm`, are not written).
pub fn to_toml_table(study: &Study) -> toml::Table {
    use toml::Value as V;
    let mut root = toml::Table::new();

    let mut s = toml::Table::new();
    s.insert("name".into(), V::String(study.name.clone()));
    s.insert("description".into(), V::String(study.description.clone()));
    s.insert(
        "unit_reading".into(),
        V::String(study.unit_reading.tag().into()),
    );
    if let Some(spec) = &study.published_choice {
        s.insert("published_choice".into(), V::String(spec.clone()));
    }
    root.insert("study".into(), V::Table(s));

    clutch_into(&mut root, study);
    types_into(&mut root, study);
    space_into(&mut root, study);
    constraints_into(&mut root, study);
    objectives_into(&mut root, study);
    search_into(&mut root, study);
    rule_into(&mut root, study);
    uncertainty_into(&mut root, study);
    for (name, section) in &study.parameter_sections {
        root.insert(name.clone(), V::Table(section.clone()));
    }
    root
}

/// `[clutch]` in file units.
fn clutch_into(root: &mut toml::Table, study: &Study) {
    use toml::Value as V;
    let c = &study.clutch;
    let mut t = toml::Table::new();
    t.insert("sprag_count".into(), int(c.sprag_count));
    t.insert("sectors".into(), int(c.sectors));
    t.insert("sprag_width_mm".into(), to_mm(c.sprag_width_m));
    t.insert(
        "limit_inner_wedge_angle_deg".into(),
        to_deg(c.limit_inner_wedge_angle_rad),
    );
    t.insert(
        "limit_outer_wedge_angle_deg".into(),
        to_deg(c.limit_outer_wedge_angle_rad),
    );
    t.insert("strut_length_mm".into(), to_mm(c.strut_length_m));
    t.insert(
        "centre_offset_lateral_mm".into(),
        to_mm(c.centre_offset_lateral_m),
    );
    t.insert(
        "centre_offset_axial_mm".into(),
        to_mm(c.centre_offset_axial_m),
    );
    t.insert(
        "design_tangential_force_n".into(),
        V::Float(c.design_tangential_force_n),
    );
    root.insert("clutch".into(), V::Table(t));
}

/// The `[[sprag_type]]` tables (inserted into `root` when there are types).
fn types_into(root: &mut toml::Table, study: &Study) {
    use toml::Value as V;
    if !study.types.is_empty() {
        let types = study
            .types
            .iter()
            .map(|ty| {
                let mut t = toml::Table::new();
                t.insert("name".into(), V::String(ty.name.clone()));
                t.insert("difference_mm".into(), to_mm(ty.difference_m));
                if let Some(e) = ty.printed_centre_distance_m {
                    t.insert("centre_distance_mm".into(), to_mm(e));
                }
                if let Some(a) = ty.printed_centre_corner_rad {
                    t.insert("centre_corner_deg".into(), to_deg(a));
                }
                V::Table(t)
            })
            .collect();
        root.insert("sprag_type".into(), V::Array(types));
    }
}

/// `[space]`.
fn space_into(root: &mut toml::Table, study: &Study) {
    use toml::Value as V;
    let sp = &study.space;
    let mut t = toml::Table::new();
    t.insert("long_types".into(), strs(&sp.long_types));
    if let Some(g) = sp.difference_grid {
        let mut gt = toml::Table::new();
        gt.insert("start".into(), to_mm(g.start_m));
        gt.insert("stop".into(), to_mm(g.stop_m));
        gt.insert("step".into(), to_mm(g.step_m));
        t.insert("difference_grid_mm".into(), V::Table(gt));
    }
    t.insert("long_per_sector".into(), ints(&sp.long_per_sector));
    t.insert("allowed_slots".into(), ints(&sp.allowed_slots));
    t.insert("sector_symmetry".into(), V::Boolean(sp.sector_symmetry));
    t.insert("all_layouts".into(), V::Boolean(sp.all_layouts));
    t.insert("two_long_types".into(), V::Boolean(sp.two_long_types));
    t.insert("per_slot_types".into(), V::Boolean(sp.per_slot_types));
    if !sp.mixed.is_empty() {
        let mixed = sp
            .mixed
            .iter()
            .map(|m| {
                let mut mt = toml::Table::new();
                mt.insert("name".into(), V::String(m.name.clone()));
                for (ty, slots) in &m.slots {
                    mt.insert(ty.clone(), ints(slots));
                }
                V::Table(mt)
            })
            .collect();
        t.insert("mixed".into(), V::Array(mixed));
    }
    root.insert("space".into(), V::Table(t));
}

/// `[constraints]` in file units.
fn constraints_into(root: &mut toml::Table, study: &Study) {
    use toml::Value as V;
    let k = &study.constraints;
    let mut t = toml::Table::new();
    t.insert("enabled".into(), strs(&k.enabled));
    t.insert(
        "friction_coefficient".into(),
        V::Float(k.friction_coefficient),
    );
    t.insert("grip_safety_factor".into(), V::Float(k.grip_safety_factor));
    t.insert("hertz_limit_mpa".into(), to_mpa(k.hertz_limit_pa));
    t.insert(
        "ring_stress_limit_mpa".into(),
        to_mpa(k.ring_stress_limit_pa),
    );
    t.insert("pce_min_margin".into(), V::Float(k.pce_min_margin));
    if let Some(v) = k.required_engagement_torque_n_m {
        t.insert("required_engagement_torque_n_m".into(), V::Float(v));
    }
    t.insert(
        "rated_overrun_speed_rad_s".into(),
        V::Float(k.rated_overrun_speed_rad_s),
    );
    if k.wear_scope == WearScope::Short {
        t.insert("wear_applies_to".into(), V::String("short".into()));
    }
    root.insert("constraints".into(), V::Table(t));
}

/// `[objectives]`.
fn objectives_into(root: &mut toml::Table, study: &Study) {
    use toml::Value as V;
    let mut t = toml::Table::new();
    t.insert("minimise".into(), strs(&study.objectives));
    root.insert("objectives".into(), V::Table(t));
}

/// `[search]`.
fn search_into(root: &mut toml::Table, study: &Study) {
    use toml::Value as V;
    let se = &study.search;
    let mut t = toml::Table::new();
    t.insert("strategy".into(), V::String(se.strategy.tag().into()));
    t.insert("budget".into(), int(se.budget));
    t.insert("initial".into(), int(se.initial));
    t.insert("batch".into(), int(se.batch));
    t.insert(
        "seed".into(),
        V::Integer(i64::try_from(se.seed).unwrap_or(i64::MAX)),
    );
    t.insert(
        "acquisition".into(),
        V::String(acquisition_tag(se.acquisition).into()),
    );
    t.insert("proposal".into(), V::String(se.proposal.tag().into()));
    if let Some(h) = &se.hypervolume_reference {
        t.insert(
            "hypervolume_reference".into(),
            V::Array(h.iter().map(|&x| V::Float(x)).collect()),
        );
    }
    t.insert("end_slots".into(), int(se.end_slots));
    t.insert("robustness_samples".into(), int(se.robustness_samples));
    t.insert("robustness_spread".into(), V::Float(se.robustness_spread));
    root.insert("search".into(), V::Table(t));
}

/// `[rule]` as declared.
fn rule_into(root: &mut toml::Table, study: &Study) {
    use toml::Value as V;
    root.insert("rule".into(), V::Table(study.rule.clone()));
}

/// `[uncertainty]`, only the keys that differ from the defaults (none when all do not).
fn uncertainty_into(root: &mut toml::Table, study: &Study) {
    use toml::Value as V;
    let u = &study.uncertainty;
    if *u != UncertaintySpec::default() {
        let mut t = toml::Table::new();
        let d = UncertaintySpec::default();
        if u.bisection_steps != d.bisection_steps {
            t.insert("bisection_steps".into(), int(u.bisection_steps));
        }
        if u.scatter_builds != d.scatter_builds {
            t.insert("scatter_builds".into(), int(u.scatter_builds));
        }
        if u.scatter_tolerance_m != d.scatter_tolerance_m {
            t.insert("scatter_tolerance_mm".into(), to_mm(u.scatter_tolerance_m));
        }
        if !u.calibrated.is_empty() {
            t.insert("calibrated".into(), strs(&u.calibrated));
        }
        if !u.assumptions.is_empty() {
            let items = u
                .assumptions
                .iter()
                .map(|a| {
                    let mut at = toml::Table::new();
                    at.insert("key".into(), V::String(a.key.clone()));
                    at.insert("low".into(), V::Float(a.low));
                    at.insert("high".into(), V::Float(a.high));
                    if !a.source.is_empty() {
                        at.insert("source".into(), V::String(a.source.clone()));
                    }
                    V::Table(at)
                })
                .collect();
            t.insert("assumption".into(), V::Array(items));
        }
        root.insert("uncertainty".into(), V::Table(t));
    }
}

/// [`to_toml_table`] as TOML text, with a header naming where the study came from.
pub fn to_toml(study: &Study) -> String {
    let table = to_toml_table(study);
    let header = format!(
        "# Study `{}` written by optimizer::study::to_toml from {} (includes merged).\n",
        study.name.replace(['\n', '\r'], " "),
        study.file.display().to_string().replace(['\n', '\r'], " ")
    );
    match toml::to_string(&table) {
        Ok(text) => header + &text,
        // Unreachable for a table of plain values; say so in the text rather than panic.
        Err(e) => format!("{header}# cannot serialise the study: {e}\n"),
    }
}
