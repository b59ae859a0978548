//! What the tool prints for a person, and the parsing of number lists given as flags.

use anyhow::Result;
use skill_babbling::evaluation::{Evaluation, MetricKey};
use skill_babbling::experiments::scaling::{Scaling, Threshold};
use skill_babbling::experiments::skill::Answer;
use skill_babbling::experiments::{Aggregate, Summary};
use std::path::Path;

/// Parses comma-separated numbers given to `flag`, e.g. `--target 0.5,0.3`.
pub fn parse_values(flag: &str, text: &str) -> Result<Vec<f64>> {
    text.split(',')
        .map(|s| {
            s.trim().parse::<f64>().map_err(|_| {
                anyhow::anyhow!(
                    "{flag} `{text}`: `{}` is not a number (expected comma-separated numbers, \
                     e.g. 0.5,0.3)",
                    s.trim()
                )
            })
        })
        .collect()
}

/// Prints a run's summary.
pub fn print_summary(summary: &Summary, out: &Path) {
    println!(
        "{}: {} episodes (seed {}, stopped: {:?}), {} prototypes",
        summary.experiment, summary.episodes, summary.seed, summary.stop_reason, summary.prototypes
    );
    let print_sets = |who: &str, ev: &Evaluation| {
        for s in &ev.sets {
            println!(
                "  {who}reaching error on {:<12} median {:.2} cm, mean {:.2} cm, quartiles [{:.2}, {:.2}] cm",
                s.name,
                100.0 * s.error.median,
                100.0 * s.error.mean,
                100.0 * s.error.p25,
                100.0 * s.error.p75
            );
            if let Some(free) = s.rollout_metrics.get(&MetricKey::COLLISION_FREE) {
                let n = s.error.count;
                println!(
                    "  {who}collision-free motions {:.0} % ({} of {n})",
                    100.0 * free,
                    (free * n as f64).round()
                );
            }
        }
    };
    if let Some(ev) = &summary.final_evaluation {
        // The latest evaluation: with a budget that is no multiple of `eval_every` it is
        // older than the last episode, and says so.
        let at = if ev.episode == summary.episodes {
            String::new()
        } else {
            format!("at episode {}: ", ev.episode)
        };
        print_sets(&at, ev);
        let rho: Vec<String> = ev
            .sets
            .iter()
            .filter_map(|s| Some(format!("{} {:.2}", s.name, s.calibration?)))
            .collect();
        if !rho.is_empty() {
            println!(
                "  expected error ranks the targets as measured: Spearman's ρ {}",
                rho.join(", ")
            );
        }
    }
    if let (Some(best), Some(last)) = (&summary.best_evaluation, &summary.final_evaluation) {
        // Said only where it is news: the best was earlier than the last evaluation.
        if best.episode != last.episode {
            print_sets(&format!("best, at episode {}: ", best.episode), best);
        }
    }
    if let Some(e) = summary.skill_episode.filter(|&e| e != summary.episodes) {
        println!("  skill.json holds the model of episode {e} (the best evaluation's)");
    }
    if let Some(ev) = &summary.baseline_evaluation {
        print_sets("baseline: ", ev);
    }
    if summary.invalid_share > 0.0 {
        println!(
            "  failed rollouts: {:.2} % (non-finite or out-of-bounds outcomes, never learned)",
            100.0 * summary.invalid_share
        );
    }
    if let Some(t) = &summary.time_per_episode_us {
        println!(
            "  time per episode (algorithm and plant): median {:.1} µs",
            t.median
        );
    }
    println!("  results in {}", out.display());
}

/// Prints the last evaluation point of a set of trials.
pub fn print_aggregate(a: &Aggregate, out: &Path) {
    println!(
        "{} trials ({}), seeds {:?}",
        a.seeds.len(),
        a.learner,
        a.seeds
    );
    if let Some(p) = a.points.last() {
        println!(
            "  at episode {} (median [25 %, 75 %] over trials):",
            p.episode
        );
        let free = format!(".{}", MetricKey::COLLISION_FREE);
        for (name, v) in &p.metrics {
            if name.ends_with(&free) {
                println!(
                    "    {name:<22} {:.1} % [{:.1}, {:.1}], worst trial {:.1} %",
                    100.0 * v.median,
                    100.0 * v.p25,
                    100.0 * v.p75,
                    100.0 * v.min
                );
            } else if name.ends_with(".median")
                || name.ends_with(".mean")
                || name.contains("coverage")
                || name == "prototypes"
            {
                let (scale, unit) = if name == "prototypes" || name.contains("coverage") {
                    (1.0, "")
                } else {
                    (100.0, " cm")
                };
                println!(
                    "    {name:<22} {:.2}{unit} [{:.2}, {:.2}]",
                    scale * v.median,
                    scale * v.p25,
                    scale * v.p75
                );
            }
        }
    }
    if let Some(b) = &a.baseline {
        for s in &b.sets {
            let free = s.rollout_metrics.get(&MetricKey::COLLISION_FREE);
            println!(
                "  baseline on {}: median error {:.2} cm{}",
                s.name,
                100.0 * s.error.median,
                free.map(|f| format!(", collision-free {:.1} %", 100.0 * f))
                    .unwrap_or_default()
            );
        }
    }
    println!("  results in {}", out.display());
}

/// Prints the scaling study.
pub fn print_scaling(s: &Scaling, out: &Path) {
    println!(
        "episodes until median error < {} cm / workspace coverage > {:.0} % (median [25 %, 75 %] of {} trials)",
        100.0 * s.error_threshold,
        100.0 * s.coverage_threshold,
        s.trials
    );
    let show = |t: &Threshold| match t.episodes {
        Some(e) => format!("{:>6.0} [{:.0}, {:.0}]", e.median, e.p25, e.p75),
        None => format!(
            "not reached by most ({} of {})",
            t.per_trial.iter().flatten().count(),
            t.per_trial.len()
        ),
    };
    for l in &s.learners {
        println!("  {}:", l.learner.to_uppercase());
        for r in &l.dofs {
            println!(
                "    {:>3} joints: error {:<22} coverage {}",
                r.dof,
                show(&r.error_below),
                show(&r.coverage_above)
            );
        }
        for (name, fit) in [("error", &l.error_fit), ("coverage", &l.coverage_fit)] {
            if let Some(f) = fit {
                println!(
                    "    linear fit ({name}): {:.2} episodes per joint + {:.1}, R² = {:.3}",
                    f.slope, f.intercept, f.r2
                );
            }
        }
    }
    println!("  results in {}", out.display());
}

fn fmt(v: &[f64]) -> String {
    v.iter()
        .map(|x| format!("{x:.4}"))
        .collect::<Vec<_>>()
        .join(", ")
}

/// Prints the answer to a target query.
pub fn print_answer(a: &Answer) {
    println!("target     ({})", fmt(&a.target));
    println!("action     ({})", fmt(&a.action));
    match (&a.reached, a.error) {
        (Some(reached), Some(error)) => {
            println!("reached    ({})  error {error:.4}", fmt(reached));
        }
        // A skill babbled on the user's own plant: nothing here can execute it.
        _ => println!("reached    unknown: the skill's plant is not a registered task"),
    }
    println!(
        "workspace  {} (nearest prototype {:.4} away, γ = {})",
        if a.inside_workspace {
            "inside the explored workspace"
        } else {
            "OUTSIDE the explored workspace: expect a large error"
        },
        a.nearest_prototype,
        a.gamma
    );
    match a.expected_error {
        Some(e) => println!("expected   error {e:.4} (measured nearby by the run's probes)"),
        None => println!("expected   unknown: the skill was learned without probes"),
    }
    if a.feasible == Some(false) {
        println!("motion     COLLIDES or leaves the joint ranges");
    }
}
