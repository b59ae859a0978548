//! The report's rows: every number the paper reports, read back from the results beside the
//! paper's value, and the differences from the paper.

use super::*;

/// A measured value in a row of the report.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "kebab-case")]
pub enum Measured {
    /// The median and quartiles over trials, in the row's unit.
    Spread {
        /// Median over trials.
        median: f64,
        /// 25th percentile.
        p25: f64,
        /// 75th percentile.
        p75: f64,
    },
    /// One number (a fit over the medians), in the row's unit.
    Value {
        /// The number.
        value: f64,
    },
    /// Not measured, and why (e.g. fewer than half the trials reached a threshold).
    Missing {
        /// Why.
        reason: String,
    },
}

impl Measured {
    fn spread(s: Spread, scale: f64) -> Measured {
        Measured::Spread {
            median: s.median * scale,
            p25: s.p25 * scale,
            p75: s.p75 * scale,
        }
    }

    fn threshold(t: &Threshold) -> Measured {
        match t.episodes {
            Some(s) => Measured::spread(s, 1.0),
            None => Measured::Missing {
                reason: format!(
                    "reached by {} of {} trials",
                    t.per_trial.iter().flatten().count(),
                    t.per_trial.len()
                ),
            },
        }
    }
}

/// One number of the paper beside its measurement.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Row {
    /// Where the paper has it, e.g. "Sect. 4.1, Fig. 3".
    pub section: String,
    /// What is measured, e.g. "mean reaching error after 17 episodes".
    pub quantity: String,
    /// The paper's value as it states it (a number, or its words where it gives none).
    pub paper: String,
    /// This implementation's value.
    pub measured: Measured,
    /// The unit of `measured` ("cm", "%", "episodes", "episodes per joint", "").
    pub unit: String,
    /// The study it comes from (its folder and settings).
    pub study: String,
    /// The command that reproduces the row alone (`OUT` stands for the suite's folder).
    pub command: String,
    /// What the row's statistic is over, e.g. "10 trials", and any remark.
    pub note: String,
}

/// One LASA shape of the appendix.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct LasaRow {
    /// The shape's name.
    pub shape: String,
    /// Via points found by the prominence rule.
    pub via_points: usize,
    /// Mean via-point error (16) of the untrained model, in cm.
    pub start_cm: f64,
    /// Mean via-point error after the episode budget, in cm.
    pub final_cm: f64,
    /// The episode budget.
    pub episodes: u64,
}

/// The suite's results: `reproduce.json`.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Reproduction {
    /// [`FORMAT`].
    pub format: String,
    /// The crate's version that ran it.
    pub version: String,
    /// How big it was.
    pub size: Size,
    /// Threads used.
    pub jobs: usize,
    /// Every study's cost, in the order they ran.
    pub studies: Vec<StudyRecord>,
    /// Studies left out, with the reason.
    pub skipped: Vec<(String, String)>,
    /// The paper's numbers and the measured ones.
    pub rows: Vec<Row>,
    /// All LASA shapes (empty without the data).
    pub lasa: Vec<LasaRow>,
}

impl Reproduction {
    /// Wall time of all studies, in seconds.
    pub fn wall_seconds(&self) -> f64 {
        self.studies.iter().map(|s| s.wall_seconds).sum()
    }
}

/// The aggregate of the trials in `dir`.
pub(super) fn aggregate_in(dir: &Path) -> Result<Aggregate> {
    read_json(&dir.join("aggregate.json"), "trial aggregate")
}

/// The spread of `metric` at `episode` (the last evaluation when `None`), scaled.
pub(super) fn at(agg: &Aggregate, episode: Option<u64>, metric: &str, scale: f64) -> Measured {
    let point = match episode {
        Some(e) => agg.points.iter().find(|p| p.episode == e),
        None => agg.points.last(),
    };
    match point.and_then(|p| p.metrics.get(metric)) {
        Some(s) => Measured::spread(*s, scale),
        None => Measured::Missing {
            reason: format!(
                "no `{metric}` at episode {}",
                episode.map_or("last".into(), |e| e.to_string())
            ),
        },
    }
}

pub(super) fn first_set(agg: &Aggregate) -> String {
    agg.sets.first().cloned().unwrap_or_default()
}

/// "1 trial", "10 trials".
pub(super) fn trials_text(n: usize) -> String {
    if n == 1 {
        "1 trial".into()
    } else {
        format!("{n} trials")
    }
}

/// The report's rows, read from the studies' files.
pub(super) fn rows(plan: &ReproducePlan) -> Result<Vec<Row>> {
    let out = &plan.out;
    let mut rows = Vec::new();
    let study = |id: &str| plan.studies.iter().find(|s| s.id == id);
    let n_of = |agg: &Aggregate| trials_text(agg.seeds.len());

    for (id, paper, episode) in [
        (HEIGHT_UP, paper("height.elbow-up"), 17),
        (HEIGHT_NS, paper("height.near-singular"), 20),
    ] {
        let Some(s) = study(id) else { continue };
        let agg = aggregate_in(&s.dir(out))?;
        let set = first_set(&agg);
        rows.push(Row {
            section: SECT_HEIGHT.into(),
            quantity: format!("{}: mean reaching error after {episode} episodes", s.title),
            paper: paper.into(),
            measured: at(&agg, Some(episode), &format!("{set}.mean"), 100.0),
            unit: "cm".into(),
            study: id.into(),
            command: s.command.clone(),
            note: format!("{}, test set `{set}` (41 heights)", n_of(&agg)),
        });
    }

    if let Some(s) = study(SCALING) {
        let Work::Scaling(plan_s) = &s.work else {
            unreachable!("the scaling study's work is a scaling plan")
        };
        let scaling: scaling::Scaling = read_json(&s.dir(out).join("scaling.json"), "scaling")?;
        // Sect. 4.2 (Figs. 5/6): the 10-joint trials of each learner.
        let ten = plan_s.groups.iter().filter(|g| g.dof == 10);
        for g in ten {
            let agg = aggregate_in(&g.trials.out)?;
            let set = first_set(&agg);
            let l = g.learner.name().to_uppercase();
            let end = plan_s.episodes;
            let command = format!(
                "skill-babbling trials planar-arm --trials {} --learner {} --episodes {end}",
                g.trials.runs.len(),
                g.learner.name()
            );
            let note = format!(
                "{}, test set `{set}` (76 targets ≥ 5 cm inside); the scaling study's 10-joint \
                 trials",
                n_of(&agg)
            );
            let mut row = |quantity: String, paper: &str, measured: Measured, unit: &str| {
                rows.push(Row {
                    section: SECT_TEN.into(),
                    quantity,
                    paper: paper.into(),
                    measured,
                    unit: unit.into(),
                    study: SCALING.into(),
                    command: command.clone(),
                    note: note.clone(),
                });
            };
            row(
                format!("10 joints, {l}: mean reaching error at episode {end}"),
                paper("ten-joints.mean"),
                at(&agg, Some(end), &format!("{set}.mean"), 100.0),
                "cm",
            );
            row(
                format!("10 joints, {l}: median reaching error at episode {end}"),
                paper("ten-joints.median"),
                at(&agg, Some(end), &format!("{set}.median"), 100.0),
                "cm",
            );
            row(
                format!("10 joints, {l}: coverage C at episode {end}"),
                paper("ten-joints.coverage"),
                at(&agg, Some(end), &format!("{set}.coverage"), 100.0),
                "%",
            );
        }
        // Sect. 4.3 (Fig. 7): thresholds per number of joints, and the fits.
        // By measure, then learner: each learner's thresholds over N, then its line.
        type Pick = fn(&scaling::DofResult) -> &Threshold;
        let measures: [(&str, Pick, bool); 2] = [
            ("to 5 cm median error", |r| &r.error_below, true),
            ("to 80 % workspace coverage", |r| &r.coverage_above, false),
        ];
        for (what, pick, is_error) in measures {
            for l in &scaling.learners {
                let name = l.learner.to_uppercase();
                let mut row = |quantity: String,
                               paper: &str,
                               measured: Measured,
                               unit: &str,
                               note: String| {
                    rows.push(Row {
                        section: SECT_SCALING.into(),
                        quantity,
                        paper: paper.into(),
                        measured,
                        unit: unit.into(),
                        study: SCALING.into(),
                        command: s.command.clone(),
                        note,
                    })
                };
                for r in &l.dofs {
                    let t = pick(r);
                    let paper = if is_error && r.dof == 10 {
                        paper("scaling.threshold-ten-joints")
                    } else {
                        paper("scaling.threshold")
                    };
                    row(
                        format!("{} joints, {name}: episodes {what}", r.dof),
                        paper,
                        Measured::threshold(t),
                        "episodes",
                        format!(
                            "{} of {} episodes",
                            trials_text(t.per_trial.len()),
                            scaling.episodes
                        ),
                    );
                }
                let fit = if is_error {
                    &l.error_fit
                } else {
                    &l.coverage_fit
                };
                let (slope, r2) = match fit {
                    Some(LinearFit { slope, r2, .. }) => (
                        Measured::Value { value: *slope },
                        Measured::Value { value: *r2 },
                    ),
                    None => {
                        let m = Measured::Missing {
                            reason: "fewer than 2 numbers of joints reached it".into(),
                        };
                        (m.clone(), m)
                    }
                };
                let paper = paper("scaling.line");
                let note = || "least-squares line through the medians".to_string();
                row(
                    format!("{name}: episodes {what}, slope of the line"),
                    paper,
                    slope,
                    "episodes per joint",
                    note(),
                );
                row(
                    format!("{name}: episodes {what}, R² of the line"),
                    paper,
                    r2,
                    "",
                    note(),
                );
            }
        }
    }

    let via: Vec<(String, f64)> = VIA_SHAPES
        .iter()
        .map(|(s, _)| format!("via-{s}"))
        .chain(
            LASA_SHAPES
                .iter()
                .map(|(s, _)| format!("via-lasa-{}", s.to_lowercase())),
        )
        .map(|id| {
            let p = paper_number(&format!("via.{id}"));
            (id, p)
        })
        .collect();
    for (id, paper) in via {
        let Some(s) = study(&id) else { continue };
        let agg = aggregate_in(&s.dir(out))?;
        let set = first_set(&agg);
        let end = agg.points.last().map_or(0, |p| p.episode);
        rows.push(Row {
            section: SECT_VIA.into(),
            quantity: format!("{}: mean via-point error (16) at episode {end}", s.title),
            paper: format!("{paper} cm"),
            measured: at(&agg, None, &format!("{set}.mean"), 100.0),
            unit: "cm".into(),
            study: id.clone(),
            command: s.command.clone(),
            note: format!("{}, test set `{set}`", n_of(&agg)),
        });
    }

    if let Some(s) = study(BIN) {
        let dir = s.dir(out);
        let agg = aggregate_in(&dir)?;
        let set = first_set(&agg);
        let end = agg.points.last().map_or(0, |p| p.episode);
        let free = format!("{set}.collision_free");
        let base = agg.baseline.as_ref().and_then(|b| {
            b.sets.first().and_then(|s| {
                s.rollout_metrics
                    .get(&crate::evaluation::MetricKey::COLLISION_FREE)
            })
        });
        let note = format!("{}, 64 targets in the bin", n_of(&agg));
        let mut row = |quantity: String, paper: &str, measured: Measured, unit: &str| {
            rows.push(Row {
                section: SECT_BIN.into(),
                quantity,
                paper: paper.into(),
                measured,
                unit: unit.into(),
                study: BIN.into(),
                command: s.command.clone(),
                note: note.clone(),
            })
        };
        row(
            "baseline (demonstration's DMP with an IK goal): collision-free motions".into(),
            paper("bin.baseline-collision-free"),
            base.map_or(
                Measured::Missing {
                    reason: "no baseline.json".into(),
                },
                |v| Measured::Value { value: v * 100.0 },
            ),
            "%",
        );
        row(
            format!("collision-free motions at episode {end}"),
            paper("bin.collision-free"),
            at(&agg, None, &free, 100.0),
            "%",
        );
        row(
            format!("mean reaching error at episode {end}"),
            paper("bin.mean"),
            at(&agg, None, &format!("{set}.mean"), 100.0),
            "cm",
        );
        let runs: Vec<PathBuf> = s.plans()[0].runs.iter().map(|r| r.dir.clone()).collect();
        // The untrained skill is the demonstration for every target, collision-free but far
        // off; what counts is the episode from which on every motion stays collision-free.
        let all_free = scaling::episodes_until_settled(&runs, |e| {
            e.sets.first().is_some_and(|s| {
                s.rollout_metrics
                    .get(&crate::evaluation::MetricKey::COLLISION_FREE)
                    .is_some_and(|&f| f >= 1.0)
            })
        })?;
        row(
            "episodes from which on all 64 motions stay collision-free".into(),
            paper("bin.all-free-from"),
            Measured::threshold(&all_free),
            "episodes",
        );
    }
    Ok(rows)
}

/// The appendix: every LASA shape's via-point error at the start and at the end.
pub(super) fn lasa_rows(plan: &ReproducePlan) -> Result<Vec<LasaRow>> {
    let Some(study) = plan.studies.iter().find(|s| s.id == LASA_ALL) else {
        return Ok(Vec::new());
    };
    let mut rows = Vec::new();
    for p in study.plans() {
        let config = p.runs[0].config()?;
        let Some(via) = via_of(&config)? else {
            return Err(Error::Config(format!(
                "the study in {} is not of via points",
                p.out.display()
            )));
        };
        let agg = aggregate_in(&p.out)?;
        let set = first_set(&agg);
        let value = |m: Measured| match m {
            Measured::Spread { median, .. } => median,
            _ => f64::NAN,
        };
        rows.push(LasaRow {
            shape: via.lasa_shape.clone().unwrap_or_default(),
            via_points: via_task(&via)?.via_points().len(),
            start_cm: value(at(&agg, Some(0), &format!("{set}.mean"), 100.0)),
            final_cm: value(at(&agg, None, &format!("{set}.mean"), 100.0)),
            episodes: config.episodes,
        });
    }
    Ok(rows)
}

/// Where this implementation departs from the paper, and why: one entry of the report's
/// section on differences.
#[derive(Clone, Debug)]
pub struct Difference {
    /// What it is about.
    pub topic: String,
    /// What differs and why (Markdown; cites docs/design.md).
    pub text: String,
}

/// Every known difference from the paper, for the report: `differences.md`, one `## topic`
/// each, its paragraph's lines joined.
pub fn differences() -> &'static [Difference] {
    static PARSED: std::sync::OnceLock<Vec<Difference>> = std::sync::OnceLock::new();
    PARSED.get_or_init(|| {
        let mut out: Vec<Difference> = Vec::new();
        for line in include_str!("differences.md").lines() {
            if let Some(topic) = line.strip_prefix("## ") {
                out.push(Difference {
                    topic: topic.trim().into(),
                    text: String::new(),
                });
            } else if let Some(d) = out.last_mut()
                && !line.trim().is_empty()
            {
                if !d.text.is_empty() {
                    d.text.push(' ');
                }
                d.text.push_str(line.trim());
            }
        }
        out
    })
}

/// The paper's values of the report's rows: `paper_values.toml`.
fn paper_values() -> &'static toml::Table {
    static PARSED: std::sync::OnceLock<toml::Table> = std::sync::OnceLock::new();
    PARSED.get_or_init(|| {
        include_str!("paper_values.toml")
            .parse()
            .expect("paper_values.toml is TOML (a test reads it)")
    })
}

/// The entry `key` (`section.name`) of `paper_values.toml`.
fn paper_value(key: &str) -> Option<&'static toml::Value> {
    let (section, name) = key.split_once('.')?;
    paper_values().get(section)?.as_table()?.get(name)
}

/// The paper's text for the row `key` (a key missing from the file reads as "?", and a test
/// checks that every key the report uses is there).
pub(super) fn paper(key: &str) -> &'static str {
    paper_value(key).and_then(|v| v.as_str()).unwrap_or("?")
}

/// The paper's number for the row `key` (NaN where the file lacks it; a test checks).
pub(super) fn paper_number(key: &str) -> f64 {
    paper_value(key)
        .and_then(|v| v.as_float().or_else(|| v.as_integer().map(|i| i as f64)))
        .unwrap_or(f64::NAN)
}
