//! The loader as a whole: the bundled study, hostile bytes, mutants of the bundled study, and
//! random valid studies round-tripped through [`to_toml`].

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use model::params::WearScope;
use proptest::prelude::*;

use super::*;
use crate::surrogate::Acquisition;

fn bundled_path() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../studies/slow_connect.toml")
}

fn bundled() -> Study {
    load(&bundled_path()).unwrap_or_else(|e| panic!("bundled study: {e}"))
}

/// Every field that `to_toml` writes.
fn assert_same_content(a: &Study, b: &Study) {
    assert_eq!(a.name, b.name);
    assert_eq!(a.description, b.description);
    assert_eq!(a.unit_reading, b.unit_reading);
    assert_eq!(a.published_choice, b.published_choice);
    assert_eq!(a.clutch, b.clutch);
    assert_eq!(a.types, b.types);
    assert_eq!(a.space, b.space);
    assert_eq!(a.constraints, b.constraints);
    assert_eq!(a.objectives, b.objectives);
    assert_eq!(a.search, b.search);
    assert_eq!(a.rule, b.rule);
    assert_eq!(a.selection_rule, b.selection_rule);
    assert_eq!(a.uncertainty, b.uncertainty);
    assert_eq!(a.parameter_sections, b.parameter_sections);
}

#[test]
fn study_uncertainty_section_is_read_and_checked() {
    let s = bundled();
    assert!(!s.uncertainty.assumptions.is_empty());
    let a = &s.uncertainty.assumptions[0];
    assert!(a.low < a.high, "{a:?}");
    let text = to_toml(&s).replace(
        "[uncertainty]",
        "[uncertainty]\nbogus = 1\nscatter_tolerance_mm = 2.0",
    );
    let text = text.replacen("key = \"constraints.", "key = \"nowhere.", 1);
    let e = load_str(&text, &s.file).expect_err("bad uncertainty keys");
    let keys: Vec<&str> = e.problems.iter().map(|p| p.key.as_str()).collect();
    assert!(keys.contains(&"uncertainty.bogus"), "{keys:?}");
    assert!(
        keys.contains(&"uncertainty.scatter_tolerance_mm"),
        "{keys:?}"
    );
    assert!(keys.contains(&"uncertainty.assumption[0].key"), "{keys:?}");
}

#[test]
fn study_bundled_loads_with_its_include() {
    let s = bundled();
    assert_eq!(s.name, "slow_connect");
    assert_eq!(s.types.len(), 5);
    assert_eq!(s.includes.len(), 1);
    assert_eq!(s.clutch.slots_per_sector(), 5);
    assert!((s.clutch.centre_offset_axial_m - 0.0416e-3).abs() < 1e-15);
    assert_eq!(s.space.mixed.len(), 4);
    let g = s.space.difference_grid.unwrap();
    assert_eq!(g.points().len(), 5);
    for t in &s.types {
        assert!(g.contains(t.difference_m), "{}", t.name);
    }
}

#[test]
fn study_bundled_round_trips_through_to_toml_exactly() {
    let s = bundled();
    let text = to_toml(&s);
    let back = load_str(&text, &s.file).unwrap_or_else(|e| panic!("{e}\n{text}"));
    assert_same_content(&s, &back);
    assert!(back.includes.is_empty(), "to_toml merges includes");
    // Values written in file units are the file's own (4.54, not 4.540000000000001).
    let original = std::fs::read_to_string(bundled_path()).unwrap();
    let value_of = |text: &str, key: &str| -> f64 {
        let line = text
            .lines()
            .find(|l| l.starts_with(&format!("{key} =")))
            .unwrap_or_else(|| panic!("no {key} in\n{text}"));
        let v = line.split('=').nth(1).unwrap().split('#').next().unwrap();
        v.trim().parse().unwrap()
    };
    for key in [
        "sprag_width_mm",
        "limit_inner_wedge_angle_deg",
        "centre_offset_axial_mm",
        "hertz_limit_mpa",
        "ring_stress_limit_mpa",
    ] {
        assert_eq!(value_of(&text, key), value_of(&original, key), "{key}");
    }
    assert_eq!(to_toml(&back), text, "to_toml is a fixed point");
}

#[test]
fn study_grid_points_never_explode() {
    let g = |a: f64, b: f64, s: f64| DifferenceGrid {
        start_m: a,
        stop_m: b,
        step_m: s,
    };
    assert_eq!(g(1e-5, 2.5e-5, 5e-6).points().len(), 4);
    assert_eq!(g(0.0, 0.0, 1e-6).points(), vec![0.0]);
    for bad in [
        g(0.0, 1.0, 0.0),
        g(0.0, 1.0, -1.0),
        g(1.0, 0.0, 0.1),
        g(f64::NAN, 1.0, 0.1),
        g(0.0, f64::INFINITY, 0.1),
        g(0.0, 1.0, f64::NAN),
    ] {
        assert!(bad.points().is_empty(), "{bad:?}");
        assert!(!bad.contains(0.5), "{bad:?}");
    }
    for huge in [
        g(0.0, 1e300, 1e-300),
        g(-1e308, 1e308, 1e-308),
        g(0.0, 1.0, 1e-12),
    ] {
        assert_eq!(huge.points().len(), DifferenceGrid::MAX_POINTS, "{huge:?}");
    }
    let spec = ClutchSpec {
        sprag_count: 15,
        sectors: 0,
        sprag_width_m: 1.0,
        limit_inner_wedge_angle_rad: 0.1,
        limit_outer_wedge_angle_rad: 0.05,
        strut_length_m: 1.0,
        centre_offset_lateral_m: 1.0,
        centre_offset_axial_m: 1.0,
        design_tangential_force_n: 1.0,
    };
    assert_eq!(spec.slots_per_sector(), 0);
}

fn expect_problems(text: &[u8], dir: &Path) -> Vec<Problem> {
    let path = dir.join("hostile.toml");
    match load_bytes(text, &path) {
        Ok(_) => Vec::new(),
        Err(e) => {
            assert!(!e.problems.is_empty());
            for p in &e.problems {
                assert!(!p.message.is_empty(), "{p:?}");
            }
            e.problems
        }
    }
}

#[test]
fn study_hostile_inputs_are_rejected_without_panicking() {
    let dir = bundled_path().parent().unwrap().to_path_buf();
    let hostile: &[&[u8]] = &[
        b"",
        b"\0",
        b"\xEF\xBB\xBF",
        b"\xFF\xFE[\0",
        b"[",
        b"[[",
        b"a=",
        b"a = [[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[",
        b"a = 1\na = 2\n",
        b"[study]\ninclude = \"/dev/zero\"\n",
        b"[study]\ninclude = \"/dev/stdin\"\n",
        b"[study]\ninclude = \"\"\n",
        b"[study]\ninclude = [\"hostile.toml\"]\n",
        b"[study]\ninclude = [1, {a = 2}, []]\n",
        b"[study]\ninclude = \"calibration/../../../../../../../../etc/passwd\"\n",
        b"[study]\ninclude = \".\"\n",
        b"study = 1\nclutch = []\nsprag_type = 5\nspace = \"x\"\nrule = []\nengine = 3\n",
        b"sprag_type = [1, 2, [3]]\n[space]\nmixed = 3\n",
        b"[clutch]\nsprag_count = 9223372036854775807\nsectors = -9223372036854775808\n",
        b"[clutch]\nsprag_count = 0\nsectors = 0\n",
        b"[clutch]\nsprag_count = 7\nsectors = 200\n[space]\nallowed_slots = [10000, 0, 9999]\nlong_per_sector = [10000]\n",
        b"[space]\ndifference_grid_mm = { start = 0, stop = 1e308, step = 1e-308 }\n",
        b"[space]\ndifference_grid_mm = { start = -1e308, stop = 1e308, step = 5e-324 }\n",
        b"[space]\ndifference_grid_mm = { start = nan, stop = inf, step = -inf }\n",
        b"[space]\ndifference_grid_mm = 3\nlong_types = [1]\n",
        b"[[space.mixed]]\nname = 1\nA = [1e300]\nB = \"x\"\n[[space.mixed]]\n",
        b"[[sprag_type]]\nname = \"\"\ndifference_mm = 1e-320\n[[sprag_type]]\nname = \"6A@1\"\ndifference_mm = 0.5\n",
        b"[rule]\nkind = 5\n",
        b"[rule]\nkind = \"weighted_sum\"\nweights = { x = nan }\n",
        b"[search]\nhypervolume_reference = [nan, 1e300, \"a\"]\nseed = -1\nbudget = 1e3\n",
        b"[search]\nstrategy = \"surrogate\"\nbudget = 1\ninitial = 10000000\nrobustness_spread = nan\n",
        b"[engine]\na = nan\nb = { c = [inf, -inf] }\nd = 1e300\n",
        b"[objectives]\nminimise = []\n[rule]\nkind = \"knee\"\n",
        b"[\"study\"]\n\"name\" = \"a\\u0000b\"\n",
        b"[study]\nname = \"../../etc\"\nunit_reading = \"kelvin\"\n",
        b"x = 1\r\ny = \r\n",
        b"\x80\x81\x82",
        "[study]\nname = \"caf\u{e9}\"\n# \u{1F600}\n".as_bytes(),
    ];
    for text in hostile {
        let problems = expect_problems(text, &dir);
        assert!(
            !problems.is_empty(),
            "accepted: {:?}",
            String::from_utf8_lossy(text)
        );
    }
}

#[test]
fn end_slots_out_of_range_is_reported_at_its_key_and_line() {
    let path = bundled_path();
    let text = std::fs::read_to_string(&path)
        .unwrap()
        .replace("[search]\n", "[search]\nend_slots = 3\n");
    let dir = path.parent().unwrap();
    let problems = expect_problems(text.as_bytes(), dir);
    let p = problems
        .iter()
        .find(|p| p.key == "search.end_slots")
        .unwrap_or_else(|| panic!("no problem at search.end_slots: {problems:?}"));
    let line = text
        .lines()
        .position(|l| l.starts_with("end_slots = 3"))
        .unwrap()
        + 1;
    assert_eq!(p.line, line);
    // The default (0) loads without the key; a valid value is kept.
    assert_eq!(bundled().search.end_slots, 0);
    let two = text.replace("end_slots = 3", "end_slots = 2");
    let study = load_bytes(two.as_bytes(), &dir.join("two.toml")).unwrap();
    assert_eq!(study.search.end_slots, 2);
}

#[test]
fn study_mutants_of_the_bundled_study_never_panic() {
    // Every line deleted, every line doubled, and the file cut at many points: each
    // variant either loads or lists at least one problem with a message.
    let path = bundled_path();
    let text = std::fs::read_to_string(&path).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    let dir = path.parent().unwrap().to_path_buf();
    let mut variants: Vec<String> = Vec::new();
    for i in 0..lines.len() {
        let mut del = lines.clone();
        del.remove(i);
        variants.push(del.join("\n") + "\n");
        let mut dup = lines.clone();
        dup.insert(i, lines[i]);
        variants.push(dup.join("\n") + "\n");
    }
    let mut at = 0;
    while at < text.len() {
        if text.is_char_boundary(at) {
            variants.push(text[..at].to_string());
        }
        at += 37;
    }
    for v in &variants {
        match load_str(v, &dir.join("variant.toml")) {
            Ok(s) => assert_eq!(s.name, "slow_connect"),
            Err(e) => {
                assert!(!e.problems.is_empty());
                assert!(e.to_string().contains("problem"));
            }
        }
    }
}

// ---- Round trip of random valid studies ----------------------------------------------

/// Draws from proptest-generated pools, so that every choice below stays valid.
struct Pick<'a> {
    u: &'a [u32],
    f: &'a [f64],
    i: usize,
    j: usize,
}

impl Pick<'_> {
    fn int(&mut self, lo: usize, hi: usize) -> usize {
        let v = self.u[self.i % self.u.len()] as usize;
        self.i += 1;
        lo + v % (hi - lo + 1)
    }
    fn frac(&mut self) -> f64 {
        let v = self.f[self.j % self.f.len()];
        self.j += 1;
        v
    }
    fn bool(&mut self) -> bool {
        self.int(0, 1) == 1
    }
    /// A value in [lo, hi): a round one (3 decimals) or an arbitrary one.
    fn range(&mut self, lo: f64, hi: f64) -> f64 {
        let x = lo + (hi - lo) * self.frac();
        if self.bool() {
            let r = (x * 1000.0).round() / 1000.0;
            if r >= lo && r < hi { r } else { x }
        } else {
            x
        }
    }
    /// A random-order subset of at least `min` items.
    fn subset<T: Clone>(&mut self, items: &[T], min: usize) -> Vec<T> {
        let mut pool: Vec<T> = items.to_vec();
        let n = self.int(min.min(pool.len()), pool.len());
        let mut out = Vec::new();
        for _ in 0..n {
            let k = self.int(0, pool.len() - 1);
            out.push(pool.remove(k));
        }
        out
    }
}

const TYPE_POOL: [&str; 8] = ["A", "B", "C", "D", "E", "Fx", "G_2", "H-1.5"];
const MIX_POOL: [&str; 4] = ["M1", "Mix", "N.b", "Z"];

fn random_study(u: &[u32], f: &[f64], description: &str) -> Study {
    let mut p = Pick { u, f, i: 0, j: 0 };
    let mm = |v: f64| v * 1e-3;

    let sectors = p.int(1, 4);
    let per = p.int(1, 8);
    let has_grid = p.bool();
    // Grid in whole micrometres (types must lie on it), e_y0 above its stop.
    let (grid_um, e_y0_mm) = if has_grid {
        let step = p.int(1, 5);
        let start = p.int(0, 3) * step;
        let points = p.int(if start == 0 { 2 } else { 1 }, 10);
        let stop = start + (points - 1) * step;
        let e_y0 = (stop + 1 + p.int(0, 900)) as f64 / 1000.0;
        (Some((start, stop, step)), e_y0)
    } else {
        (None, p.range(0.05, 1.0))
    };
    let v_deg = p.range(1.0, 89.0);
    let w_deg = v_deg * (0.05 + 0.9 * p.frac());
    let clutch = ClutchSpec {
        sprag_count: sectors * per,
        sectors,
        sprag_width_m: mm(p.range(0.1, 100.0)),
        limit_inner_wedge_angle_rad: v_deg.to_radians(),
        limit_outer_wedge_angle_rad: w_deg.to_radians(),
        strut_length_m: mm(p.range(0.1, 1000.0)),
        centre_offset_lateral_m: mm(p.range(0.01, 10.0)),
        centre_offset_axial_m: mm(e_y0_mm),
        design_tangential_force_n: p.range(0.1, 1e6),
    };

    let n_types = if has_grid { p.int(0, 5) } else { p.int(1, 5) };
    let names = p.subset(&TYPE_POOL, n_types);
    let names: Vec<String> = names.iter().take(n_types).map(|s| s.to_string()).collect();
    let types: Vec<SpragTypeSpec> = names
        .iter()
        .map(|name| {
            let d_mm = match grid_um {
                Some((start, stop, step)) => {
                    let first = if start == 0 { 1 } else { 0 };
                    let n = (stop - start) / step;
                    let k = p.int(first.min(n), n);
                    let um = start + k * step;
                    if um == 0 {
                        step as f64 / 1000.0
                    } else {
                        um as f64 / 1000.0
                    }
                }
                None => e_y0_mm * (0.01 + 0.98 * p.frac()),
            };
            SpragTypeSpec {
                name: name.clone(),
                difference_m: mm(d_mm),
                printed_centre_distance_m: p.bool().then(|| mm(p.range(0.01, 10.0))),
                printed_centre_corner_rad: p.bool().then(|| p.range(-80.0, 80.0).to_radians()),
            }
        })
        .collect();

    let slots: Vec<usize> = (0..per).collect();
    let allowed_slots = p.subset(&slots, 1);
    let counts: Vec<usize> = (1..=allowed_slots.len()).collect();
    let long_per_sector = p.subset(&counts, 1);
    let long_types = p.subset(&names, if grid_um.is_some() { 0 } else { 1 });
    let mut mixed = Vec::new();
    if !names.is_empty() {
        let mix_names = p.subset(&MIX_POOL, 0);
        for m in mix_names.iter().take(2) {
            let k = p.int(1, names.len().min(2).min(per));
            let chosen = p.subset(&names, k);
            let chosen = &chosen[..k];
            let mut free = p.subset(&slots, k);
            let mut slot_lists = Vec::new();
            for (n, t) in chosen.iter().enumerate() {
                let take = if n + 1 == chosen.len() {
                    free.len()
                } else {
                    p.int(1, free.len() - (chosen.len() - n - 1))
                };
                let rest = free.split_off(take);
                slot_lists.push((t.clone(), free));
                free = rest;
            }
            slot_lists.sort();
            mixed.push(MixedSpec {
                name: m.to_string(),
                slots: slot_lists,
            });
        }
    }
    let space = SpaceSpec {
        long_types,
        difference_grid: grid_um.map(|(a, b, s)| DifferenceGrid {
            start_m: mm(a as f64 / 1000.0),
            stop_m: mm(b as f64 / 1000.0),
            step_m: mm(s as f64 / 1000.0),
        }),
        long_per_sector,
        allowed_slots,
        sector_symmetry: true,
        all_layouts: p.bool(),
        two_long_types: p.bool(),
        per_slot_types: false,
        mixed,
    };

    let constraints = ConstraintSpec {
        enabled: p
            .subset(&CONSTRAINT_NAMES, 0)
            .into_iter()
            .map(String::from)
            .collect(),
        friction_coefficient: p.range(0.01, 1.0),
        grip_safety_factor: p.range(0.5, 10.0),
        hertz_limit_pa: p.range(1.0, 1e5) * 1e6,
        ring_stress_limit_pa: p.range(1.0, 1e5) * 1e6,
        pce_min_margin: p.range(0.0, 0.99),
        required_engagement_torque_n_m: if p.bool() {
            Some(p.range(0.01, 1e6))
        } else {
            None
        },
        rated_overrun_speed_rad_s: p.range(1.0, 1e5),
        wear_scope: if p.bool() {
            WearScope::Short
        } else {
            WearScope::All
        },
    };
    let objectives: Vec<String> = p
        .subset(&OBJECTIVE_NAMES, 1)
        .into_iter()
        .map(String::from)
        .collect();
    let strategy = if p.bool() {
        StrategyKind::Exhaustive
    } else {
        StrategyKind::Surrogate
    };
    let budget = p.int(1, 1000);
    let search = SearchSpec {
        strategy,
        budget,
        initial: p.int(1, budget),
        batch: p.int(1, 100),
        seed: ((p.int(0, u32::MAX as usize) as u64) << 31) ^ p.int(0, u32::MAX as usize) as u64,
        acquisition: if p.bool() {
            Acquisition::Parego
        } else {
            Acquisition::Ehvi
        },
        proposal: if p.bool() {
            Proposal::List
        } else {
            Proposal::Encoding
        },
        hypervolume_reference: p
            .bool()
            .then(|| objectives.iter().map(|_| p.range(0.1, 1e6)).collect()),
        end_slots: p.int(0, 2),
        robustness_samples: p.int(0, 100),
        robustness_spread: p.range(0.0, 0.89),
    };

    let mut rule = toml::Table::new();
    let v = toml::Value::String;
    match p.int(0, 3) {
        0 => {
            rule.insert("kind".into(), v("min_objective".into()));
            let k = p.int(0, objectives.len() - 1);
            rule.insert("objective".into(), v(objectives[k].clone()));
        }
        1 => {
            rule.insert("kind".into(), v("lexicographic".into()));
            let order = p.subset(&objectives, 1);
            rule.insert(
                "order".into(),
                toml::Value::Array(order.into_iter().map(v).collect()),
            );
            rule.insert(
                "tolerance_rel".into(),
                toml::Value::Float(p.range(0.0, 0.1)),
            );
        }
        2 if objectives.len() >= 2 => {
            rule.insert("kind".into(), v("knee".into()));
        }
        _ => {
            rule.insert("kind".into(), v("weighted_sum".into()));
            let weights: toml::Table = objectives
                .iter()
                .map(|o| (o.clone(), toml::Value::Float(p.range(0.01, 1.0))))
                .collect();
            rule.insert("weights".into(), toml::Value::Table(weights));
        }
    }
    let ties = p.subset(&["long_count", "layout_gap_spread"], 0);
    if !ties.is_empty() {
        let list = ties
            .into_iter()
            .map(|m| {
                let mut t = toml::Table::new();
                t.insert("metric".into(), v(m.into()));
                let prefer = if p.bool() { "min" } else { "max" };
                t.insert("prefer".into(), v(prefer.into()));
                toml::Value::Table(t)
            })
            .collect();
        rule.insert("tie_break".into(), toml::Value::Array(list));
    }

    let mut parameter_sections = BTreeMap::new();
    for section in p.subset(&Study::PARAMETER_SECTIONS, 0) {
        let mut t = toml::Table::new();
        for k in 0..p.int(0, 4) {
            let value = match p.int(0, 4) {
                0 => toml::Value::Float(p.range(-1e6, 1e6)),
                1 => toml::Value::Integer(p.int(0, 1 << 30) as i64 - (1 << 29)),
                2 => toml::Value::Boolean(p.bool()),
                3 => toml::Value::String(description.chars().rev().collect()),
                _ => toml::Value::Array(
                    (0..p.int(0, 3))
                        .map(|_| toml::Value::Float(p.range(-1.0, 1.0)))
                        .collect(),
                ),
            };
            t.insert(format!("p{k}"), value);
        }
        parameter_sections.insert(section.to_string(), t);
    }

    let name: String = (0..p.int(1, 20))
        .map(|_| {
            let alphabet = b"abcXYZ019_-";
            alphabet[p.int(0, alphabet.len() - 1)] as char
        })
        .collect();
    Study {
        file: PathBuf::from("/nonexistent/generated/study.toml"),
        name,
        description: description.to_string(),
        unit_reading: if p.bool() {
            UnitReading::Rad
        } else {
            UnitReading::Deg
        },
        published_choice: p.bool().then(|| "baseline".to_string()),
        includes: Vec::new(),
        clutch,
        types,
        space,
        constraints,
        objectives,
        search,
        selection_rule: toml::Value::Table(rule.clone())
            .try_into()
            .expect("a generated rule is valid"),
        rule,
        uncertainty: UncertaintySpec::default(),
        parameter_sections,
        key_lines: BTreeMap::new(),
        document: toml::Table::new(),
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(1000))]

    /// Random valid studies: to TOML text and back, equal field by field (bit for bit).
    #[test]
    fn study_random_valid_studies_round_trip(
        u in proptest::collection::vec(any::<u32>(), 64),
        f in proptest::collection::vec(0.0f64..1.0, 64),
        description in "\\PC{0,40}",
    ) {
        let s = random_study(&u, &f, &description);
        let text = to_toml(&s);
        let back = match load_str(&text, &s.file) {
            Ok(b) => b,
            Err(e) => return Err(TestCaseError::fail(format!("{e}\n{text}"))),
        };
        prop_assert_eq!(&back.name, &s.name);
        prop_assert_eq!(&back.description, &s.description);
        prop_assert_eq!(back.unit_reading, s.unit_reading);
        prop_assert_eq!(&back.published_choice, &s.published_choice);
        prop_assert_eq!(&back.clutch, &s.clutch);
        prop_assert_eq!(&back.types, &s.types);
        prop_assert_eq!(&back.space, &s.space);
        prop_assert_eq!(&back.constraints, &s.constraints);
        prop_assert_eq!(&back.objectives, &s.objectives);
        prop_assert_eq!(&back.search, &s.search);
        prop_assert_eq!(&back.rule, &s.rule);
        prop_assert_eq!(&back.selection_rule, &s.selection_rule);
        prop_assert_eq!(&back.parameter_sections, &s.parameter_sections);
        prop_assert_eq!(&back.document, &to_toml_table(&s));
        prop_assert!(back.includes.is_empty());
        // Every key of the text has a line.
        for key in ["clutch.sprag_count", "search.seed", "rule.kind", "space.allowed_slots"] {
            prop_assert!(back.key_lines.get(key).is_some_and(|(_, l)| *l > 0), "{}", key);
        }
        prop_assert_eq!(to_toml(&back), text);
    }
}
