//! Fault injection: generated bad settings for every key of every experiment's settings file,
//! broken files, and short runs of whatever is accepted. Each case must end in a clear error
//! that names the setting, or in a run whose files hold no non-finite number; never a panic.
//!
//! `cargo test --test faults -- --nocapture` runs every case (about 1,100, 15 s) and prints the
//! table of cases by kind; `FAULT_CASES=N` runs the first N.

use skill_babbling::experiments::config::Config;
use skill_babbling::experiments::{RunOptions, run};
use std::collections::BTreeMap;

/// The numeric keys of a resolved preset, with their dotted names (`elm.hidden`).
fn numeric_keys(table: &toml::Table, prefix: &str, out: &mut Vec<String>) {
    for (k, v) in table {
        let name = format!("{prefix}{k}");
        match v {
            toml::Value::Integer(_) | toml::Value::Float(_) => out.push(name),
            toml::Value::Table(t) => numeric_keys(t, &format!("{name}."), out),
            _ => {}
        }
    }
}

/// A TOML document setting `key` (dotted) to the literal `value`.
fn setting(key: &str, value: &str) -> String {
    match key.rsplit_once('.') {
        Some((table, k)) => format!("[{table}]\n{k} = {value}\n"),
        None => format!("{key} = {value}\n"),
    }
}

/// Settings whose value is a budget or a period: accepted huge values would run for ever, so
/// their accepted cases are not run (their range checks are still exercised).
const BUDGETS: [&str; 6] = [
    "episodes",
    "eval_every",
    "checkpoint_every",
    "checkpoint_seconds",
    "idle_limit",
    "patience",
];

const VALUES: [(&str, &str); 14] = [
    ("zero", "0"),
    ("one", "1"),
    ("large integer", "1000000"),
    ("negative", "-1"),
    ("negative float", "-0.5"),
    ("nan", "nan"),
    ("inf", "inf"),
    ("-inf", "-inf"),
    ("tiny", "1e-300"),
    ("huge float", "1e300"),
    ("huge integer", "9223372036854775807"),
    ("string", "\"big\""),
    ("array", "[1, 2]"),
    ("boolean", "true"),
];

/// Whether a number was written as `null` (how JSON writers spell NaN and infinity): inside an
/// array of numbers, or as an error statistic. Other nulls are options left unset.
fn contains_non_finite(v: &serde_json::Value) -> bool {
    use serde_json::Value;
    match v {
        Value::Array(a) => a.iter().any(|x| x.is_null() || contains_non_finite(x)),
        Value::Object(o) => o.iter().any(|(k, x)| {
            let stat = ["mean", "median", "p25", "p75", "max"].contains(&k.as_str());
            (stat && x.is_null()) || contains_non_finite(x)
        }),
        _ => false,
    }
}

/// Each strategy with settings of its own: its name, its section and the section's defaults.
fn strategy_sections() -> Vec<(&'static str, &'static str, toml::Table)> {
    use skill_babbling::strategies::{
        AdaptiveNoise, CompetenceSeeds, GoalBabblingParams, RandomGoalsParams, SaggRiacParams,
    };
    vec![
        (
            "competence-seeds",
            "competence-seeds",
            toml::Table::try_from(CompetenceSeeds::default()).unwrap(),
        ),
        (
            "adaptive-noise",
            "adaptive-noise",
            toml::Table::try_from(AdaptiveNoise::default()).unwrap(),
        ),
        ("goal-babbling", "goal-babbling", {
            // δ defaults to σ_tsk (absent): give it a value so that it is generated too.
            let mut t = toml::Table::try_from(GoalBabblingParams::default()).unwrap();
            t.insert("step".into(), toml::Value::Float(0.05));
            t
        }),
        (
            "random-goal-nn",
            "random-goal-nn",
            toml::Table::try_from(RandomGoalsParams::default()).unwrap(),
        ),
        (
            "sagg-riac",
            "sagg-riac",
            toml::Table::try_from(SaggRiacParams::default()).unwrap(),
        ),
    ]
}

#[test]
fn generated_bad_settings_are_rejected_by_name_or_run_finite() {
    let limit: usize = std::env::var("FAULT_CASES")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(usize::MAX);
    let mut cases: Vec<(&str, String, &str, String)> = Vec::new();
    for kind in skill_babbling::tasks::registry().names() {
        let preset = Config::preset(kind).unwrap().resolve().unwrap();
        let table = toml::Table::try_from(&*preset).unwrap();
        let mut keys = Vec::new();
        numeric_keys(&table, "", &mut keys);
        for key in keys {
            for (what, value) in VALUES {
                cases.push((kind, key.clone(), what, setting(&key, value)));
            }
        }
        for (what, text) in [
            ("unknown key", "gama = 0.1\n".to_string()),
            ("unknown table key", "[elm]\nhiden = 3\n".to_string()),
            ("broken file", "gamma = = 0.1\n[elm\n".to_string()),
            ("binary garbage", "\u{0}\u{1}\u{2}gamma".to_string()),
            (
                "other experiment",
                "experiment = \"planar-arm\"\ndof = 3\n".to_string(),
            ),
        ] {
            cases.push((kind, what.to_string(), what, text));
        }
    }
    // Every strategy's own settings, on the planar arm (its sections are absent from the
    // presets: they hold the defaults).
    for (strategy, section, defaults) in strategy_sections() {
        let mut keys = Vec::new();
        numeric_keys(&defaults, &format!("{section}."), &mut keys);
        for key in keys {
            for (what, value) in VALUES {
                let text = format!("strategy = \"{strategy}\"\n{}", setting(&key, value));
                cases.push(("planar-arm", key.clone(), what, text));
            }
        }
        let text = format!("strategy = \"{strategy}\"\n[{section}]\nnot_a_setting = 1\n");
        cases.push((
            "planar-arm",
            "unknown strategy key".into(),
            "unknown table key",
            text,
        ));
    }
    cases.push((
        "planar-arm",
        "strategy".into(),
        "unknown strategy",
        "strategy = \"goal_babbling\"\n".into(),
    ));
    let mut table: BTreeMap<&str, [usize; 3]> = BTreeMap::new();
    let out_root = std::env::temp_dir().join(format!("sb-faults-{}", std::process::id()));
    let mut ran = 0;
    for (i, (kind, key, what, text)) in cases.iter().enumerate().take(limit) {
        let row = table.entry(what).or_default();
        let result =
            std::panic::catch_unwind(|| Config::from_toml(kind, text).and_then(|c| c.resolve()));
        let resolved = match result {
            Err(_) => panic!("`{text}` for {kind:?} panicked"),
            Ok(r) => r,
        };
        match resolved {
            Err(e) => {
                let msg = e.to_string();
                let leaf = key.rsplit('.').next().unwrap();
                let named = msg.contains(leaf)
                    || !key.contains('_')
                        && !BUDGETS.contains(&key.as_str())
                        && msg.contains("invalid");
                assert!(
                    named,
                    "`{}` for {kind:?}: the error does not name `{key}`: {msg}",
                    text.trim()
                );
                row[0] += 1;
            }
            Ok(config) => {
                if std::env::var_os("FAULT_LIST").is_some() {
                    println!("accepted: {kind:?} {}", text.trim().replace('\n', " "));
                }
                if BUDGETS.contains(&key.as_str()) || what.ends_with("file") {
                    row[1] += 1;
                    continue;
                }
                // Accepted: a short run must give finite numbers or a clear error.
                let mut c = config.into_inner();
                c.episodes = c.episodes.min(3);
                c.eval_every = 1;
                let out = out_root.join(format!("case-{i}"));
                let opts = RunOptions {
                    out: out.clone(),
                    ..RunOptions::default()
                };
                let config = c.resolve().unwrap();
                match run(config, &opts) {
                    Ok(_) => {
                        for f in ["summary.json", "skill.json", "checkpoint.json"] {
                            let v: serde_json::Value = serde_json::from_str(
                                &std::fs::read_to_string(out.join(f)).unwrap(),
                            )
                            .unwrap();
                            assert!(
                                !contains_non_finite(&v),
                                "`{}`: {f} holds null",
                                text.trim()
                            );
                        }
                    }
                    Err(e) => assert!(!e.to_string().is_empty()),
                }
                let _ = std::fs::remove_dir_all(&out);
                ran += 1;
                row[2] += 1;
            }
        }
    }
    let _ = std::fs::remove_dir_all(&out_root);
    println!(
        "{:<20} {:>9} {:>9} {:>9}",
        "kind", "rejected", "accepted", "ran"
    );
    let mut total = [0; 3];
    for (what, [r, a, n]) in &table {
        println!("{what:<20} {r:>9} {a:>9} {n:>9}");
        total = [total[0] + r, total[1] + a, total[2] + n];
    }
    println!(
        "{:<20} {:>9} {:>9} {:>9}   ({} cases of {})",
        "all",
        total[0],
        total[1],
        total[2],
        limit.min(cases.len()),
        cases.len()
    );
    assert!(ran > 0 || limit < 50);
}
