//! A synthetic [`ReportInput`] for tests and demos (`ReportInput::example()`).
//!
//! The numbers are made up but shaped like the slow-connect study: a baseline type and long
//! types A–E, twenty two-type designs plus mixed ones, failed designs below the minimum long
//! count, an infeasible simulated design, a cached and a screened one, a three-point front,
//! baseline and recommended traces with per-sprag forces (long sprags loading first). They
//! exercise every part of the report; they are not results.

use crate::schema as s;

use crate::input::*;

const BASE_PEAK: f64 = 7673.64;
const BASE_TE: f64 = 0.0386;
const BASE_TR: f64 = 0.0188;
const SLOTS: usize = 15;

fn objectives(k: f64, n: u32) -> Objectives {
    let c = f64::from(n) / 3.0;
    Objectives {
        peak_accel_rad_s2: BASE_PEAK * (1.0 - 0.05 * k) * (0.85 + 0.03 * (c - 2.0).powi(2)),
        engagement_time_s: BASE_TE * (1.0 - 0.06 * k - 0.02 * c),
        response_time_s: BASE_TR * (1.0 - 0.07 * k - 0.025 * c),
    }
}

fn default_slots(per_sector: usize, first: usize) -> Vec<usize> {
    (0..3)
        .flat_map(|s| (0..per_sector).map(move |j| s * 5 + first + j))
        .collect()
}

fn slots_text(slots: &[usize]) -> String {
    slots
        .iter()
        .map(|s| s.to_string())
        .collect::<Vec<_>>()
        .join(",")
}

fn margins(k: f64, n: u32, min_count: u32, strength_hit: f64, wear_hit: f64) -> Vec<Margin> {
    let ratio = (f64::from(n) - f64::from(min_count)) / f64::from(min_count);
    [
        ("angle", 0.20 + 0.01 * k),
        ("lift", 0.32 - 0.02 * k),
        ("pce", 0.5 * ratio),
        ("strength", 0.15 - 0.01 * k - strength_hit),
        ("wear", 0.25 - wear_hit),
        ("min long count", ratio),
    ]
    .into_iter()
    .map(|(c, m)| Margin {
        constraint: c.to_owned(),
        margin: m,
    })
    .collect()
}

fn binding(m: &[Margin]) -> Option<String> {
    m.iter()
        .min_by(|a, b| a.margin.total_cmp(&b.margin))
        .map(|m| m.constraint.clone())
}

fn dominates(a: &Objectives, b: &Objectives) -> bool {
    let (a, b) = (
        [a.peak_accel_rad_s2, a.engagement_time_s, a.response_time_s],
        [b.peak_accel_rad_s2, b.engagement_time_s, b.response_time_s],
    );
    a.iter().zip(&b).all(|(x, y)| x <= y) && a.iter().zip(&b).any(|(x, y)| x < y)
}

fn trace(label: &str, long_slots: &[usize], long_type: &str, long_first: bool) -> Trace {
    let n = 801;
    let ts = 0.010;
    let (amp, decay, period) = if long_first {
        (45.0, 0.007, 0.020)
    } else {
        (72.0, 0.012, 0.030)
    };
    let time_s: Vec<f64> = (0..n).map(|i| i as f64 * 1e-4).collect();
    let mut inner = Vec::with_capacity(n);
    let mut outer = Vec::with_capacity(n);
    for &t in &time_s {
        if t < ts {
            inner.push(1800.0 + 20_000.0 * t);
            outer.push(2100.0 - 10_000.0 * t);
        } else {
            let tau = t - ts;
            let w = 2000.0 + 2000.0 * tau;
            let d = amp * (-tau / decay).exp() * (std::f64::consts::TAU * tau / period).sin();
            inner.push(w + 0.4 * d);
            outer.push(w - 0.6 * d);
        }
    }
    let accel: Vec<f64> = (0..n)
        .map(|i| {
            let (a, b) = (i.saturating_sub(1), (i + 1).min(n - 1));
            (outer[b] - outer[a]) / (time_s[b] - time_s[a])
        })
        .collect();
    let sprag_long: Vec<bool> = (0..SLOTS).map(|s| long_slots.contains(&s)).collect();
    let sprag_types: Vec<String> = sprag_long
        .iter()
        .map(|&l| {
            if l {
                long_type.to_owned()
            } else {
                "baseline".to_owned()
            }
        })
        .collect();
    let forces = (0..SLOTS)
        .map(|s| {
            let (t0, fss) = match (long_first, sprag_long[s]) {
                (true, true) => (ts + 0.0003 + 2e-5 * s as f64, 6500.0),
                (true, false) => (ts + 0.0040 + 2e-5 * s as f64, 5600.0),
                (false, _) => (ts + 0.0005 + 5e-5 * s as f64, 5900.0),
            };
            time_s
                .iter()
                .map(|&t| {
                    if t < t0 {
                        0.0
                    } else {
                        let u = t - t0;
                        fss * (1.0 - (-u / 0.003).exp())
                            * (1.0 + 0.15 * (-u / 0.01).exp() * (u / 0.002).sin())
                    }
                })
                .collect()
        })
        .collect();
    let forces: Vec<Vec<f64>> = forces;
    let sprag_peak_force_n = forces
        .iter()
        .map(|f| f.iter().copied().fold(0.0, f64::max))
        .collect();
    Trace {
        label: label.to_owned(),
        time_s,
        inner_speed_rad_s: inner,
        outer_speed_rad_s: outer,
        outer_accel_rad_s2: accel,
        sprag_normal_force_n: forces,
        force: "elastic (Hertz) normal force, damping excluded".into(),
        sprag_peak_force_n,
        sprag_types,
        sprag_long,
    }
}

/// The sprag types of the example and their minimum long counts.
const TYPES: [&str; 5] = ["A", "B", "C", "D", "E"];
const MIN_COUNTS: [u32; 5] = [4, 4, 4, 5, 5];

impl ReportInput {
    /// A complete synthetic input exercising every part of the report (see the module
    /// docs). For tests, including the binary's end-to-end tests; not real results.
    #[doc(hidden)]
    pub fn example() -> ReportInput {
        let unit_reading =
            "rad: the source study's engagement figures are read as rad/s and rad/s^2".to_owned();
        let mut evaluations = evaluations();
        let pareto = mark_front(&mut evaluations);
        let rec_row = evaluations
            .iter()
            .find(|r| r.design == "6E")
            .cloned()
            .expect("6E is in the example");
        let baseline = RunSummary {
            design: "baseline".into(),
            types: String::new(),
            slots: String::new(),
            objectives: Some(Objectives {
                peak_accel_rad_s2: 7512.3,
                engagement_time_s: 0.0379,
                response_time_s: 0.0195,
            }),
            max_speed_difference_rad_s: Some(71.8),
        };
        let recommended = RunSummary {
            design: rec_row.design.clone(),
            types: rec_row.types.clone(),
            slots: rec_row.slots.clone(),
            objectives: rec_row.objectives,
            max_speed_difference_rad_s: rec_row.max_speed_difference_rad_s,
        };
        let rec_slots = default_slots(2, 1);
        let traces = vec![
            trace("baseline", &[], "baseline", false),
            trace("6E", &rec_slots, "E", true),
        ];
        let traces_for_strength = traces[1].clone();
        let rule = "among feasible designs on the front, minimise peak_accel_rad_s2; \
                    ties within 2 % broken by engagement_time_s"
            .to_owned();
        let rec_obj = rec_row.objectives.expect("6E is simulated");
        let summary = summary(&rec_row, &pareto, &evaluations, &unit_reading);
        ReportInput {
            liftoff_tests: Vec::new(),
            study_designs: Vec::new(),
            study: study_info(unit_reading, rule),
            statics: statics(),
            rated_overrun_speed_rad_s: 1300.0,
            evaluations,
            pareto,
            baseline: Some(baseline),
            recommended: Some(recommended),
            recommendation: recommendation(&rec_row, &rec_obj),
            traces,
            reference: reference(),
            decision: Some(DecisionBasis {
                decided_by: "9E, the next candidate, drops out on peak outer-ring acceleration."
                    .into(),
                tolerance_rel: 0.02,
                ranking_objective: "peak_accel_rad_s2".into(),
                objectives: vec![
                    "peak_accel_rad_s2".into(),
                    "engagement_time_s".into(),
                    "response_time_s".into(),
                ],
                engine_rtol: 1e-6,
                calibration_residual_max: Some(0.012),
                calibration_residual_quantity: Some("engagement time".into()),
                closest_constraint: Some(ClosestConstraint {
                    key: "pce".into(),
                    name: "limit attitude (PCE)".into(),
                    margin: 0.05,
                    detail: "smallest margin to the limit attitude during the run 0.15".into(),
                }),
            }),
            strength: Some(strength_check(&traces_for_strength)),
            summary,
        }
    }
}

/// One statics row of the example: the numbers that the report shows, the rest shaped alike.
struct TypeNumbers {
    name: &'static str,
    difference_mm: f64,
    wedge_deg: (f64, f64),
    force_n: (f64, f64),
    p0_mpa: (f64, f64),
    hoop_mpa: f64,
    lift_mm: (f64, f64),
    pce_margin: f64,
    min_long_count: Option<usize>,
    liftoff_rad_s: (f64, f64),
    margins: [f64; 4],
}

fn type_row(n: TypeNumbers) -> s::statics::TypeStaticsRow {
    use s::statics::CheckRow;
    s::statics::TypeStaticsRow {
        centre_corner_deg: 42.0,
        centre_distance_mm: 1.6 + n.difference_mm,
        constraints: ["angle", "lift", "pce", "strength"]
            .iter()
            .zip(n.margins)
            .map(|(name, m)| {
                let check = CheckRow {
                    detail: format!("example margin {m:.2}"),
                    margin: Some(m),
                    ok: m >= 0.0,
                };
                ((*name).to_owned(), check)
            })
            .collect(),
        design_torque_n_m: 160.0,
        difference_mm: n.difference_mm,
        inner_normal_force_n: n.force_n.0,
        inner_wedge_angle_deg: n.wedge_deg.0,
        installed_attitude_deg: 1.2,
        lift_available_mm: n.lift_mm.1,
        lift_needed_mm: n.lift_mm.0,
        liftoff_rad_s_max: n.liftoff_rad_s.1,
        liftoff_rad_s_min: n.liftoff_rad_s.0,
        liftoff_rpm_max: n.liftoff_rad_s.1 * 30.0 / std::f64::consts::PI,
        liftoff_rpm_min: n.liftoff_rad_s.0 * 30.0 / std::f64::consts::PI,
        limit_attitude_deg: 6.5,
        loaded: None,
        long_only_capacity: Vec::new(),
        min_long_count: n.min_long_count,
        name: n.name.to_owned(),
        outer_normal_force_n: n.force_n.1,
        outer_wedge_angle_deg: n.wedge_deg.1,
        p0_inner_mpa: n.p0_mpa.0,
        p0_outer_mpa: n.p0_mpa.1,
        pce_margin: n.pce_margin,
        reference_clearance_mm: 0.01,
        ring_hoop_stress_mpa: n.hoop_mpa,
        ring_total_stress_mpa: n.hoop_mpa * 1.1,
        run_liftoff_rad_s_max: n.liftoff_rad_s.1,
        run_liftoff_rad_s_min: n.liftoff_rad_s.0,
    }
}

/// The statics table: the baseline type, then the long types.
fn statics() -> Vec<s::statics::TypeStaticsRow> {
    let mut statics = vec![type_row(TypeNumbers {
        name: "baseline",
        difference_mm: 0.0,
        wedge_deg: (3.6290, 2.0751),
        force_n: (5897.0, 5903.2),
        p0_mpa: (2210.0, 1820.0),
        hoop_mpa: 148.2,
        lift_mm: (0.0412, 0.0655),
        pce_margin: 0.37,
        min_long_count: None,
        liftoff_rad_s: (1268.32, 1340.54),
        margins: [0.21, 0.37, 0.37, 0.16],
    })];
    for (k, (name, min)) in TYPES.iter().zip(MIN_COUNTS).enumerate() {
        let kf = (k + 1) as f64;
        let rise = 1.0 + 0.022 * kf;
        statics.push(type_row(TypeNumbers {
            name,
            difference_mm: 0.005 * kf,
            wedge_deg: (3.6290 - 0.031 * kf, 2.0751 - 0.017 * kf),
            force_n: (5897.0 + 21.0 * kf, 5903.2 + 21.5 * kf),
            p0_mpa: (2210.0 + 12.0 * kf, 1820.0 + 10.0 * kf),
            hoop_mpa: 148.2 + 0.6 * kf,
            lift_mm: (0.0412 + 0.0011 * kf, 0.0655 - 0.0009 * kf),
            pce_margin: 0.37 - 0.03 * kf,
            min_long_count: Some(min as usize),
            liftoff_rad_s: (1268.32 * rise, 1340.54 * rise),
            margins: [
                0.21 + 0.01 * kf,
                0.32 - 0.02 * kf,
                0.37 - 0.03 * kf,
                0.15 - 0.01 * kf,
            ],
        }));
    }
    statics
}

/// Every evaluated design: five types x counts 3, 6, 9, 12 in the default layout, mixed B+D
/// designs and one the surrogate screened out.
fn evaluations() -> Vec<EvaluationRow> {
    let mut evaluations = Vec::new();
    for (k, (name, min)) in TYPES.iter().zip(MIN_COUNTS).enumerate() {
        let kf = (k + 1) as f64;
        for n in [3u32, 6, 9, 12] {
            let slots = default_slots(n as usize / 3, 1);
            let strength_hit = if *name == "A" && n == 12 { 0.21 } else { 0.0 };
            let wear_hit = if *name == "A" && n == 6 { 0.27 } else { 0.0 };
            let m = margins(kf, n, min, strength_hit, wear_hit);
            let failed = n < min;
            let infeasible = m.iter().any(|x| x.margin < 0.0);
            evaluations.push(EvaluationRow {
                design: format!("{n}{name}"),
                types: (*name).into(),
                slots: slots_text(&slots),
                long_count: n,
                difference_mm: 0.005 * kf,
                feasible: !infeasible && !failed,
                failed,
                reason: if failed {
                    Some(format!(
                        "simulation failed: {n} long sprags cannot carry the torque alone; \
                             they pass the limit attitude (PCE) and slip"
                    ))
                } else if infeasible {
                    Some(format!(
                        "constraint violated: {}",
                        binding(&m).unwrap_or_default()
                    ))
                } else {
                    None
                },
                binding_constraint: binding(&m),
                source: if *name == "A" {
                    EvaluationSource::Cache
                } else {
                    EvaluationSource::Simulated
                },
                on_front: false,
                objectives: (!failed).then(|| objectives(kf, n)),
                max_speed_difference_rad_s: (!failed).then_some(74.52 * (1.0 - 0.06 * kf)),
                margins: m,
            });
        }
    }
    // Mixed B+D designs.
    for (_name, b, d) in [
        ("G", vec![1], vec![2]),
        ("H", vec![1, 2], vec![3]),
        ("I", vec![1], vec![2, 3]),
        ("J", vec![1, 3], vec![2, 4]),
    ] {
        let bs: Vec<usize> = (0..3)
            .flat_map(|s| b.iter().map(move |j| s * 5 + j))
            .collect();
        let ds: Vec<usize> = (0..3)
            .flat_map(|s| d.iter().map(move |j| s * 5 + j))
            .collect();
        let n = (bs.len() + ds.len()) as u32;
        let keff = (2.0 * bs.len() as f64 + 4.0 * ds.len() as f64) / f64::from(n);
        let m = margins(keff, n, 4, 0.0, 0.0);
        let mut all: Vec<usize> = bs.iter().chain(&ds).copied().collect();
        all.sort_unstable();
        evaluations.push(EvaluationRow {
            design: format!("B@{}+D@{}", slots_text(&bs), slots_text(&ds)),
            types: "B+D".into(),
            slots: slots_text(&all),
            long_count: n,
            difference_mm: 0.020,
            feasible: true,
            failed: false,
            reason: None,
            binding_constraint: binding(&m),
            source: EvaluationSource::Simulated,
            on_front: false,
            objectives: Some(objectives(keff, n)),
            max_speed_difference_rad_s: Some(74.52 * (1.0 - 0.06 * keff)),
            margins: m,
        });
    }
    // A design the surrogate screened out (never simulated, no objectives).
    let m = margins(5.0, 6, 5, 0.0, 0.0);
    evaluations.push(EvaluationRow {
        design: "E@1,3,6,8,11,13".into(),
        types: "E".into(),
        slots: "1,3,6,8,11,13".into(),
        long_count: 6,
        difference_mm: 0.025,
        feasible: true,
        failed: false,
        reason: Some("screened out by the surrogate: predicted to be dominated".into()),
        binding_constraint: binding(&m),
        source: EvaluationSource::Screened,
        on_front: false,
        objectives: None,
        max_speed_difference_rad_s: None,
        margins: m,
    });
    evaluations
}

/// Marks the Pareto front among the feasible simulated designs and returns its indices.
fn mark_front(evaluations: &mut [EvaluationRow]) -> Vec<usize> {
    let candidates: Vec<(usize, Objectives)> = evaluations
        .iter()
        .enumerate()
        .filter(|(_, r)| r.feasible && !r.failed && r.source != EvaluationSource::Screened)
        .filter_map(|(i, r)| r.objectives.map(|o| (i, o)))
        .collect();
    let pareto: Vec<usize> = candidates
        .iter()
        .filter(|(_, o)| !candidates.iter().any(|(_, p)| dominates(p, o)))
        .map(|(i, _)| *i)
        .collect();
    for &i in &pareto {
        evaluations[i].on_front = true;
    }
    pareto
}

/// The study block.
fn study_info(unit_reading: String, rule: String) -> StudyInfo {
    StudyInfo {
        name: "slow_connect".into(),
        description: "Unequal-length (slow-connect) sprag clutch, 15 sprags in 3 \
                              sectors: choose the long-sprag type, count and layout that cut \
                              the engagement impact without overloading the long sprags. \
                              (Synthetic example data.)"
            .into(),
        file: "studies/slow_connect.toml".into(),
        unit_reading,
        strategy: "exhaustive".into(),
        seed: 42,
        rule,
        assumptions: vec![
            "Rings and cage are rigid bodies; sprags are rigid with compliant line \
                     contacts (force = k·δ^e + damping)."
                .into(),
            "Constant resistance torque on the outer ring after release.".into(),
            "Ring bore radii, sprag mass and spring moment as calibrated; see \
                     Calibration."
                .into(),
        ],
        calibration: calibration(),
    }
}

/// The calibration of the example's parameters.
fn calibration() -> Option<CalibrationInfo> {
    Some(CalibrationInfo {
        objective: "least squares on the relative errors of the baseline run's \
                                t_r, t_e, peak acceleration and Δω_max"
            .into(),
        optimiser: "Nelder–Mead (argmin), at most 400 iterations".into(),
        parameters: vec![
            CalibrationParameter {
                name: "contact_stiffness".into(),
                value: 2.1e9,
                unit: "N/m^1.1".into(),
                bounds: None,
                at_bound: None,
                relative_std: None,
            },
            CalibrationParameter {
                name: "contact_damping".into(),
                value: 1.2e4,
                unit: "N·s/m".into(),
                bounds: None,
                at_bound: None,
                relative_std: None,
            },
            CalibrationParameter {
                name: "friction_coefficient".into(),
                value: 0.08,
                unit: "1".into(),
                bounds: None,
                at_bound: None,
                relative_std: None,
            },
            CalibrationParameter {
                name: "load_torque".into(),
                value: 850.0,
                unit: "N·m".into(),
                bounds: None,
                at_bound: None,
                relative_std: None,
            },
        ],
        residuals: [
            ("response time", BASE_TR, 0.0195, "s"),
            ("engagement time", BASE_TE, 0.0379, "s"),
            ("peak outer-ring acceleration", BASE_PEAK, 7512.3, "rad/s^2"),
            ("max speed difference", 74.52, 71.8, "rad/s"),
        ]
        .into_iter()
        .map(|(n, target, model, unit)| Residual {
            name: n.into(),
            target,
            model,
            unit: unit.into(),
            relative: (model - target) / target,
        })
        .collect(),
        degrees_of_freedom: None,
        identifiability: None,
        leave_one_out: Vec::new(),
    })
}

/// The recommendation of 6E and its reasons (always present).
fn recommendation(rec_row: &EvaluationRow, rec_obj: &Objectives) -> Option<Recommendation> {
    Some(Recommendation {
        design: "6E".into(),
        why: vec![
            format!(
                "lowest peak outer-ring acceleration on the front: {:.0} rad/s^2 \
                         (baseline 7512 rad/s^2)",
                rec_obj.peak_accel_rad_s2
            ),
            "every constraint holds with margin >= 0.1".into(),
            "6 long sprags, above the computed minimum of 5 for type E".into(),
        ],
        margins: rec_row.margins.clone(),
    })
}

/// The model against the source study's reference values.
fn reference() -> Vec<ReferenceComparison> {
    vec![
        ReferenceComparison {
            quantity: "baseline inner wedge angle".into(),
            study_value: 3.6308,
            model_value: Some(3.6290),
            unit: "deg".into(),
            note: "study Table 3".into(),
        },
        ReferenceComparison {
            quantity: "baseline outer normal force".into(),
            study_value: 5908.69,
            model_value: Some(5903.2),
            unit: "N".into(),
            note: "study Table 3".into(),
        },
        ReferenceComparison {
            quantity: "baseline response time".into(),
            study_value: BASE_TR,
            model_value: Some(0.0195),
            unit: "s".into(),
            note: "study Table 4; includes the overload/slip episode".into(),
        },
        ReferenceComparison {
            quantity: "baseline engagement time".into(),
            study_value: BASE_TE,
            model_value: Some(0.0379),
            unit: "s".into(),
            note: "study Table 4".into(),
        },
        ReferenceComparison {
            quantity: "baseline peak outer-ring acceleration".into(),
            study_value: BASE_PEAK,
            model_value: Some(7512.3),
            unit: "rad/s^2".into(),
            note: "printed rad/s^2; may be deg/s^2 (PHYSICS.md §6)".into(),
        },
        ReferenceComparison {
            quantity: "lift-off test value".into(),
            study_value: 1325.0,
            model_value: None,
            unit: "rad/s".into(),
            note: "printed rpm, really rad/s; not modelled here".into(),
        },
    ]
}

/// The one-at-a-time sensitivity of 6E (objectives `rec`): the Hertz limit flips it to 9E at
/// its low end, the load torque moves its peak acceleration by about ±3 %.
fn sensitivity(rec: &Objectives) -> Vec<s::Sensitivity> {
    let design = |spec: &str| s::Answer::Design {
        design: spec.into(),
    };
    let at = |peak_factor: f64| {
        Some(vec![
            rec.peak_accel_rad_s2 * peak_factor,
            rec.engagement_time_s,
            rec.response_time_s,
        ])
    };
    vec![
        s::Sensitivity {
            parameter: "constraints.hertz_limit_mpa".into(),
            unit: "MPa".into(),
            nominal: 4600.0,
            low: 4200.0,
            high: 4600.0,
            source: "4200 nominal, 4600 maximum".into(),
            calibrated: false,
            answer_at_low: design("9E"),
            answer_at_high: design("6E"),
            flips_at: Some(4410.0),
            flips_to: Some(design("9E")),
            objectives_at_low: at(1.0),
            objectives_at_high: at(1.0),
        },
        s::Sensitivity {
            parameter: "engine.load_torque_n_m".into(),
            unit: "N·m".into(),
            nominal: 15.8,
            low: 14.2,
            high: 17.4,
            source: "calibrated; ±10 %".into(),
            calibrated: true,
            answer_at_low: design("6E"),
            answer_at_high: design("6E"),
            flips_at: None,
            flips_to: None,
            objectives_at_low: at(0.969),
            objectives_at_high: at(1.029),
        },
    ]
}

/// Manufacturing scatter of 6E and the runner-up 9E: 40 builds each, their peak acceleration
/// spread ±0.4 % around the design's own value.
fn scatter(evaluations: &[EvaluationRow]) -> s::Scatter {
    let entry = |design: &str| {
        let nominal = evaluations
            .iter()
            .find(|r| r.design == design)
            .and_then(|r| r.objectives)
            .expect("the example simulates 6E and 9E");
        let mut values: Vec<f64> = (0..40)
            .map(|i| nominal.peak_accel_rad_s2 * (1.0 + 2e-4 * (((i * 37) % 40) as f64 - 20.0)))
            .collect();
        values.sort_by(f64::total_cmp);
        let percentiles = s::Percentiles {
            p5: Some(values[2]),
            p50: Some(values[20]),
            p95: Some(values[37]),
            values: values.len(),
            build_values: values,
        };
        s::ScatterEntry {
            design: design.into(),
            builds: 40,
            pass_share: Some(0.95),
            nominal: schema_objectives(Some(nominal)),
            objectives: [("peak_accel_rad_s2".to_owned(), percentiles)].into(),
            failures: [("pce".to_owned(), 2)].into(),
        }
    };
    s::Scatter {
        recommended: entry("6E"),
        tolerance_mm: 0.0025,
        distribution: "example".into(),
        runner_up: Some(entry("9E")),
    }
}

/// The report's objectives as the summary keys them (`None`: not simulated).
fn schema_objectives(o: Option<Objectives>) -> s::Objectives {
    s::Objectives(
        [
            ("peak_accel_rad_s2", o.map(|o| o.peak_accel_rad_s2)),
            ("engagement_time_s", o.map(|o| o.engagement_time_s)),
            ("response_time_s", o.map(|o| o.response_time_s)),
        ]
        .into_iter()
        .map(|(k, v)| (k.to_owned(), v))
        .collect(),
    )
}

/// The strength check of the example's recommended trace: a line contact's p0 ∝ √N, scaled
/// so that 5900 N gives 2200 MPa.
fn strength_check(trace: &Trace) -> StrengthCheck {
    let p0 = |n: f64| 2200.0 * (n / 5900.0).sqrt();
    let sprags: Vec<SpragStrength> = trace
        .sprag_peak_force_n
        .iter()
        .enumerate()
        .map(|(slot, &n)| SpragStrength {
            slot,
            type_name: trace.sprag_types[slot].clone(),
            peak_force_n: n,
            p0_mpa: p0(n),
            peak_total_force_n: 1.4 * n,
        })
        .collect();
    let limit_mpa = 4200.0;
    let p_max = sprags.iter().map(|s| s.p0_mpa).fold(0.0, f64::max);
    StrengthCheck {
        design: trace.label.clone(),
        force: trace.force.clone(),
        limit_mpa,
        margin: 1.0 - p_max / limit_mpa,
        sprags,
    }
}

/// The example's summary.json: the typed summary, shaped like a run's.
fn summary(
    rec_row: &EvaluationRow,
    pareto: &[usize],
    evaluations: &[EvaluationRow],
    unit_reading: &str,
) -> s::Summary {
    let objectives = schema_objectives;
    let slots =
        |text: &str| -> Vec<usize> { text.split(',').filter_map(|s| s.parse().ok()).collect() };
    let count =
        |source: EvaluationSource| evaluations.iter().filter(|r| r.source == source).count();
    // The rule the example's text describes.
    let rule: optimizer::rule::SelectionRule = serde_json::from_str(
        r#"{"kind": "lexicographic", "order": ["peak_accel_rad_s2", "engagement_time_s"], "tolerance_rel": 0.02}"#,
    )
    .expect("a valid rule");
    s::Summary {
        study: "slow_connect (example)".into(),
        study_file: "studies/slow_connect.toml".into(),
        units: unit_reading.to_owned(),
        unit_reading: optimizer::study::UnitReading::Rad,
        engine_version: "example".into(),
        objectives: vec![
            "peak_accel_rad_s2".into(),
            "engagement_time_s".into(),
            "response_time_s".into(),
        ],
        strategy: s::StrategySummary::Exhaustive,
        recommended: Some(s::Recommended {
            design: rec_row.design.clone(),
            explicit: format!("{}@{}", rec_row.types, rec_row.slots),
            types: vec![rec_row.types.clone()],
            slots: slots(&rec_row.slots),
            long_count: rec_row.long_count as usize,
            objectives: objectives(rec_row.objectives),
            margins: rec_row
                .margins
                .iter()
                .map(|m| (m.constraint.clone(), s::finite(m.margin)))
                .collect(),
            why: vec!["lowest peak outer-ring acceleration on the front".into()],
            runner_up: Some("9E".into()),
            equivalents: Vec::new(),
            on_strict_front: rec_row.on_front,
            strict_front_pick: None,
        }),
        baseline: Some(s::Baseline {
            design: "baseline".into(),
            objectives: objectives(Some(Objectives {
                peak_accel_rad_s2: 7512.3,
                engagement_time_s: 0.0379,
                response_time_s: 0.0195,
            })),
            feasible: true,
        }),
        pareto: pareto
            .iter()
            .map(|&i| {
                let r = &evaluations[i];
                s::ParetoEntry {
                    design: r.design.clone(),
                    types: r.types.split('+').map(str::to_owned).collect(),
                    slots: slots(&r.slots),
                    objectives: objectives(r.objectives),
                }
            })
            .collect(),
        hypervolume: Some(s::Hypervolume {
            value: 1.234e-3,
            reference_point: vec![8000.0, 0.045, 0.025],
            declared: false,
        }),
        evaluations: s::EvaluationCounts {
            candidates: evaluations.len(),
            simulated: count(EvaluationSource::Simulated),
            from_cache: count(EvaluationSource::Cache),
            screened_by_surrogate: count(EvaluationSource::Screened),
            screened_by_constraints: 0,
            infeasible: evaluations.iter().filter(|r| !r.feasible).count(),
            failed: evaluations.iter().filter(|r| r.failed).count(),
        },
        termination: optimizer::search::Termination::Exhausted,
        rule,
        robustness: Some(robustness()),
        sensitivity: rec_row
            .objectives
            .as_ref()
            .map(sensitivity)
            .unwrap_or_default(),
        scatter: Some(scatter(evaluations)),
        analysis_searches: s::AnalysisSearches {
            searches: 0,
            simulated: 0,
            from_cache: 0,
            failed_simulations: 0,
            scatter_builds_simulated: 0,
        },
        published_choice: Some(published_choice(rec_row, evaluations)),
    }
}

/// The example's published choice: 9E against the pick, its counts from the example's rows
/// (its ranks stated, not derived: the example has no rule engine behind it).
fn published_choice(rec_row: &EvaluationRow, evaluations: &[EvaluationRow]) -> s::PublishedChoice {
    let row = evaluations
        .iter()
        .find(|r| r.design == "9E")
        .expect("9E is in the example");
    let feasible: Vec<&EvaluationRow> = evaluations.iter().filter(|r| r.feasible).collect();
    let value = |r: &EvaluationRow, k: usize| {
        r.objectives
            .map(|o| [o.peak_accel_rad_s2, o.engagement_time_s, o.response_time_s][k])
    };
    let base = [7512.3, 0.0379, 0.0195];
    let objectives = ["peak_accel_rad_s2", "engagement_time_s", "response_time_s"]
        .iter()
        .enumerate()
        .map(|(k, name)| {
            let (v, p) = (value(row, k), value(rec_row, k));
            s::PublishedObjective {
                objective: (*name).into(),
                value: v,
                pick_value: p,
                relative_to_pick: v.zip(p).map(|(v, p)| v / p - 1.0),
                baseline_share_of_gap: v.zip(p).map(|(v, p)| (v - p) / base[k]),
                strictly_better: v.map_or(0, |v| {
                    feasible
                        .iter()
                        .filter(|r| value(r, k).is_some_and(|x| x < v))
                        .count()
                }),
                calibration_residual: Some([0.17, 0.15, 0.05][k]),
            }
        })
        .collect();
    s::PublishedChoice {
        design: row.design.clone(),
        explicit: format!("{}@{}", row.types, row.slots),
        feasible: row.feasible,
        reason: row.reason.clone(),
        pick: rec_row.design.clone(),
        ranked_among: feasible.len(),
        rank_under_rule: Some(2),
        rank_under_strict_rule: Some(3),
        objectives,
    }
}

/// The example's robustness of 6E: 200 samples, two other answers.
fn robustness() -> s::Robustness {
    let alternative = |design: &str, count: usize| s::RobustnessAlternative {
        design: Some(design.into()),
        share: Some(count as f64 / 200.0),
        count,
        same_types_and_count: Some(false),
    };
    s::Robustness {
        nominal: Some("6E".into()),
        samples: 200,
        requested: 200,
        resampled: 3,
        resample_reasons: [("no valid clutch".to_string(), 3)].into(),
        same_share: Some(0.87),
        inputs: vec![
            "constraints.friction_coefficient".into(),
            "constraints.hertz_limit_mpa".into(),
        ],
        alternatives: vec![alternative("9E", 21), alternative("6D", 5)],
        method: "example".into(),
    }
}
