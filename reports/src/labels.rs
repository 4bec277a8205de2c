//! Keys in words: objective and metric names, constraint names and the unit a dotted key's
//! suffix carries. The report derives its labels from the keys [`crate::schema::Summary`]
//! holds with these, and the optimiser's sentences (`workflow::job`) use the same ones, so
//! that a key reads alike in the `why` sentences, the tables and the plots.

/// A metric or objective key in words ("peak outer-ring acceleration"; another key with its
/// underscores as spaces).
pub fn metric_label(name: &str) -> String {
    match name {
        "peak_accel_rad_s2" => "peak outer-ring acceleration",
        "engagement_time_s" => "engagement time",
        "response_time_s" => "response time",
        "max_speed_difference_rad_s" => "maximum speed difference",
        "long_count" => "number of long sprags",
        "layout_gap_spread" => "spread of the gaps between long sprags (0: evenly spaced)",
        "long_type_count" => "number of long sprag types",
        "difference_mm" => "largest wedge difference",
        other => return other.replace('_', " "),
    }
    .to_string()
}

/// A constraint key in words ("limit attitude (PCE)"; another key with its underscores as
/// spaces).
pub fn constraint_label(name: &str) -> String {
    match name {
        "angle" => "gripping angle",
        "lift" => "lift",
        "pce" => "limit attitude (PCE)",
        "strength_hertz" => "Hertz contact pressure",
        "strength_ring" => "ring stress",
        "wear" => "wear (lift-off below the rated overrun speed)",
        "min_long_count" => "minimum long-sprag count",
        "buildable" => "buildable geometry",
        other => return other.replace('_', " "),
    }
    .to_string()
}

/// The unit of a dotted key, from the suffix of its last part (`engine.load_torque_n_m` →
/// "N·m", `peak_accel_rad_s2` → "rad/s²"; "" without a known suffix: dimensionless).
pub fn unit_of_key(key: &str) -> String {
    let k = key.rsplit('.').next().unwrap_or(key);
    for (suffix, unit) in [
        ("_kg_m2", "kg·m²"),
        ("_n_m", "N·m"),
        ("_s_m", "s/m"),
        ("_rad_s2", "rad/s²"),
        ("_rad_s", "rad/s"),
        ("_mpa", "MPa"),
        ("_pa", "Pa"),
        ("_mm", "mm"),
        ("_deg", "°"),
        ("_n", "N"),
        ("_m", "m"),
        ("_s", "s"),
    ] {
        if k.ends_with(suffix) {
            return unit.to_string();
        }
    }
    String::new()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn keys_read_in_words_with_their_units() {
        assert_eq!(
            metric_label("peak_accel_rad_s2"),
            "peak outer-ring acceleration"
        );
        assert_eq!(metric_label("some_metric"), "some metric");
        assert_eq!(constraint_label("pce"), "limit attitude (PCE)");
        assert_eq!(constraint_label("run failed"), "run failed");
        assert_eq!(unit_of_key("engine.load_torque_n_m"), "N·m");
        assert_eq!(unit_of_key("peak_accel_rad_s2"), "rad/s²");
        assert_eq!(unit_of_key("engagement_time_s"), "s");
        assert_eq!(unit_of_key("constraints.friction_coefficient"), "");
    }
}
