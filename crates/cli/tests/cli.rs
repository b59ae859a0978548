//! The `skill-babbling` binary as a user runs it: a short run, its files, queries, resume and
//! every kind of bad input.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_skill-babbling"))
}

fn run(args: &[&str]) -> Output {
    bin().args(args).output().expect("the binary runs")
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn stdout(o: &Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned()
}

fn tmp(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!(
        "skill-babbling-cli-test-{}-{name}",
        std::process::id()
    ));
    let _ = std::fs::remove_dir_all(&dir);
    dir
}

/// Fails with exit code 2 and a message containing every one of `needles`, without a panic.
fn assert_rejected(o: &Output, needles: &[&str]) {
    let err = stderr(o);
    assert_eq!(
        o.status.code(),
        Some(2),
        "expected a clean error, got {:?}: {err}",
        o.status
    );
    assert!(!err.contains("panicked"), "{err}");
    for n in needles {
        assert!(err.contains(n), "`{n}` missing from: {err}");
    }
}

/// Sends `child` a SIGINT, as a Ctrl-C in its terminal would.
fn ctrl_c(child: &std::process::Child) {
    let sent = Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(sent.success());
}

fn episodes_without_timing(dir: &Path) -> Vec<serde_json::Value> {
    std::fs::read_to_string(dir.join("episodes.jsonl"))
        .unwrap()
        .lines()
        .map(|l| {
            let mut v: serde_json::Value = serde_json::from_str(l).unwrap();
            let o = v.as_object_mut().unwrap();
            o.remove("elapsed_us");
            o.remove("plant_us");
            v
        })
        .collect()
}

#[test]
fn short_run_writes_results_and_answers_queries() {
    let out = tmp("run");
    let o = run(&[
        "run",
        "planar-arm",
        "--episodes",
        "40",
        "--seed",
        "3",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stdout(&o).contains("margin5cm"), "{}", stdout(&o));
    for f in [
        "settings.toml",
        "episodes.jsonl",
        "summary.json",
        "skill.json",
        "checkpoint.json",
    ] {
        assert!(out.join(f).exists(), "{f} missing");
    }
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["episodes"], 40);
    let sets = summary["final_evaluation"]["sets"].as_array().unwrap();
    assert_eq!(sets.len(), 2);
    assert!(sets[0]["error"]["median"].as_f64().unwrap() < 0.2);
    assert!(summary["time_per_episode_us"]["median"].as_f64().unwrap() > 0.0);
    let lines = episodes_without_timing(&out);
    assert_eq!(lines.len(), 41, "episode 0 plus 40 episodes");
    assert!(lines[40]["evaluation"].is_object());
    // The settings file is a valid config: the resolved seed is in it.
    let settings = std::fs::read_to_string(out.join("settings.toml")).unwrap();
    assert!(
        settings.contains("seed = 3") && settings.contains("sigma_act"),
        "{settings}"
    );

    let q = run(&[
        "query",
        out.to_str().unwrap(),
        "--target",
        "0.5,0.3",
        "--json",
    ]);
    assert!(q.status.success(), "{}", stderr(&q));
    let a: serde_json::Value = serde_json::from_str(&stdout(&q)).unwrap();
    assert_eq!(a["action"].as_array().unwrap().len(), 10);
    assert_eq!(a["inside_workspace"], true);
    let far = run(&["query", out.to_str().unwrap(), "--target", "-0.9,-0.9"]);
    assert!(far.status.success());
    assert!(stdout(&far).contains("OUTSIDE"), "{}", stdout(&far));
    // The skill says how far to trust it: measured when the run ended, larger outside.
    let near = a["expected_error"].as_f64().unwrap();
    assert!(near > 0.0 && near < 0.2, "{a}");
    assert!(
        stdout(&far).contains("expected   error"),
        "{}",
        stdout(&far)
    );
    assert!(sets[0]["calibration"].as_f64().is_some(), "{summary}");

    // A second run into the same folder must not silently overwrite it.
    let again = run(&[
        "run",
        "planar-arm",
        "--episodes",
        "5",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_rejected(&again, &["--resume", "--force"]);
    std::fs::remove_dir_all(&out).unwrap();
}

/// `--probes 0` runs without measuring the skill (its query says so); a bad count is refused
/// by name.
#[test]
fn probes_can_be_turned_off_and_are_checked() {
    let out = tmp("no-probes");
    let o = run(&[
        "run",
        "planar-arm",
        "--episodes",
        "20",
        "--probes",
        "0",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let settings = std::fs::read_to_string(out.join("settings.toml")).unwrap();
    assert!(settings.contains("probes = 0"), "{settings}");
    let q = run(&["query", out.to_str().unwrap(), "--target", "0.5,0.3"]);
    assert!(stdout(&q).contains("without probes"), "{}", stdout(&q));
    let refused = tmp("bad-probes");
    let bad = run(&[
        "run",
        "planar-arm",
        "--probes",
        "101",
        "--out",
        refused.to_str().unwrap(),
    ]);
    assert_rejected(&bad, &["probes", "101", "[0, 100]"]);
    assert!(!refused.exists(), "a refused run makes no folder");
    std::fs::remove_dir_all(&out).unwrap();
}

/// The hybrid learner through the tool: a run, its skill file answering a query, and a resume
/// to a larger budget that equals a run never stopped.
#[test]
fn hybrid_runs_queries_and_resumes_exactly() {
    let (a, b) = (tmp("hybrid-a"), tmp("hybrid-b"));
    let (sa, sb) = (a.to_str().unwrap(), b.to_str().unwrap());
    let go = |out: &str, episodes: &str, resume: bool| {
        let mut args = vec!["run", "planar-arm", "--episodes", episodes, "--out", out];
        // A resume continues with the run's own settings.
        if resume {
            args.push("--resume");
        } else {
            args.extend(["--dof", "4", "--learner", "hybrid"]);
        }
        let o = run(&args);
        assert!(o.status.success(), "{}", stderr(&o));
    };
    go(sa, "40", false);
    let settings = std::fs::read_to_string(a.join("settings.toml")).unwrap();
    assert!(
        settings.contains("learner = \"hybrid\"") && settings.contains("[hybrid]"),
        "{settings}"
    );
    let skill = std::fs::read_to_string(a.join("skill.json")).unwrap();
    assert!(
        skill.contains("\"hybrid\""),
        "the skill file names no hybrid model"
    );
    let q = run(&["query", sa, "--target", "0.4,0.3", "--json"]);
    assert!(q.status.success(), "{}", stderr(&q));
    let answer: serde_json::Value = serde_json::from_str(&stdout(&q)).unwrap();
    assert_eq!(answer["action"].as_array().unwrap().len(), 4);
    go(sa, "70", true);
    go(sb, "70", false);
    assert_eq!(episodes_without_timing(&a), episodes_without_timing(&b));
    std::fs::remove_dir_all(&a).unwrap();
    std::fs::remove_dir_all(&b).unwrap();
}

/// Ctrl-C stops a run after its episode with exit code 130 and a checkpoint; resuming it to a
/// larger budget gives the same episodes as a run that was never stopped, with every
/// exploration strategy (their goal paths, regions, memories and noise factors are in the
/// checkpoint).
#[test]
fn ctrl_c_exits_130_and_resumes_exactly_with_every_strategy() {
    let config = tmp("sigint-strategies.toml");
    std::fs::write(&config, "checkpoint_every = 10\ncheckpoint_seconds = 0.0\n").unwrap();
    let cfg = config.to_str().unwrap();
    for strategy in &skill_babbling::strategies::StrategyKind::ALL {
        let strategy = strategy.name();
        let (a, b) = (
            tmp(&format!("sigint-{strategy}-a")),
            tmp(&format!("sigint-{strategy}-b")),
        );
        let (sa, sb) = (a.to_str().unwrap(), b.to_str().unwrap());
        let common = ["run", "planar-arm", "--dof", "3", "--strategy", strategy];
        let mut child = spawn_quiet(
            &[
                &common[..],
                &["--episodes", "100000000", "--config", cfg, "--out", sa],
            ]
            .concat(),
        );
        wait_for_file(&a.join("checkpoint.json"), 60);
        ctrl_c(&child);
        let status = wait_at_most(
            &mut child,
            std::time::Duration::from_secs(30),
            "a run after Ctrl-C",
        );
        assert_eq!(status.code(), Some(130), "{strategy}: {status:?}");
        let summary: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(a.join("summary.json")).unwrap())
                .unwrap();
        assert_eq!(summary["strategy"], strategy);
        let budget = (summary["episodes"].as_u64().unwrap() + 25).to_string();
        let r = run(&[
            "run",
            "planar-arm",
            "--out",
            sa,
            "--resume",
            "--episodes",
            &budget,
        ]);
        assert!(r.status.success(), "{strategy}: {}", stderr(&r));
        let r = run(&[
            &common[..],
            &["--episodes", &budget, "--config", cfg, "--out", sb],
        ]
        .concat());
        assert!(r.status.success(), "{strategy}: {}", stderr(&r));
        assert_eq!(
            episodes_without_timing(&a),
            episodes_without_timing(&b),
            "{strategy}"
        );
        std::fs::remove_dir_all(&a).unwrap();
        std::fs::remove_dir_all(&b).unwrap();
    }
    std::fs::remove_file(&config).unwrap();
}

/// Waits until `path` exists; fails the test after `seconds`.
fn wait_for_file(path: &Path, seconds: u64) {
    let started = std::time::Instant::now();
    while !path.exists() {
        assert!(
            started.elapsed().as_secs() < seconds,
            "no {} after {seconds} s",
            path.display()
        );
        std::thread::sleep(std::time::Duration::from_millis(5));
    }
}

/// The tool with `args`, its output discarded, running.
fn spawn_quiet(args: &[&str]) -> std::process::Child {
    bin()
        .args(args)
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap()
}

/// Waits at most `limit` for `child` to exit; kills it and fails the test if it does not.
fn wait_at_most(
    child: &mut std::process::Child,
    limit: std::time::Duration,
    what: &str,
) -> std::process::ExitStatus {
    let started = std::time::Instant::now();
    loop {
        if let Some(status) = child.try_wait().unwrap() {
            return status;
        }
        if started.elapsed() > limit {
            let _ = child.kill();
            panic!("{what}: still running after {limit:?}");
        }
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
}

/// A Ctrl-C during a slow setup (the reach raster of a 1000-joint arm takes a minute or more)
/// ends the command within a second or so, with exit code 130 and no checkpoint to trust.
#[test]
fn ctrl_c_during_a_slow_setup_exits_at_once() {
    let dir = tmp("sigint-setup");
    let mut child = bin()
        .args(["run", "planar-arm", "--dof", "1000", "--episodes", "10"])
        .args(["--out", dir.to_str().unwrap()])
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    // settings.toml is written just before the setup starts.
    wait_for_file(&dir.join("settings.toml"), 30);
    std::thread::sleep(std::time::Duration::from_millis(200));
    let sent = std::time::Instant::now();
    ctrl_c(&child);
    let status = wait_at_most(
        &mut child,
        std::time::Duration::from_secs(20),
        "the setup after Ctrl-C",
    );
    let took = sent.elapsed();
    let mut err = String::new();
    std::io::Read::read_to_string(child.stderr.as_mut().unwrap(), &mut err).unwrap();
    assert_eq!(status.code(), Some(130), "{status:?}: {err}");
    assert!(
        err.contains("stopped by the user during the reach raster"),
        "{err}"
    );
    assert!(!dir.join("checkpoint.json").exists() && !dir.join("summary.json").exists());
    eprintln!("setup stopped {took:?} after the Ctrl-C");
    std::fs::remove_dir_all(&dir).unwrap();
}

/// SIGKILL at random moments of a run, each followed by `--resume` until it finishes: every
/// resumed run equals the uninterrupted one (timing aside), with every exploration strategy
/// (each keeps state of its own in the checkpoint). `scripts/kill-resume` does the same at the
/// issue's size (20 kills of 2000-episode runs, bin picking and trials too).
#[test]
fn sigkill_at_random_moments_then_resume_equals_an_uninterrupted_run() {
    let config = tmp("sigkill-config.toml");
    // Checkpoints every 20 episodes (not every 5 s), so that kills land between many of them.
    std::fs::write(&config, "checkpoint_every = 20\ncheckpoint_seconds = 0.0\n").unwrap();
    let episodes = 300;
    let args = |out: &Path, strategy: &str| -> Vec<String> {
        [
            "run",
            "planar-arm",
            "--dof",
            "4",
            "--episodes",
            &episodes.to_string(),
            "--strategy",
            strategy,
            "--config",
        ]
        .iter()
        .map(|s| s.to_string())
        .chain([
            config.to_str().unwrap().into(),
            "--out".into(),
            out.to_str().unwrap().into(),
        ])
        .collect()
    };
    let final_eval = |dir: &Path| -> serde_json::Value {
        let s: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap())
                .unwrap();
        s["final_evaluation"].clone()
    };
    // Shifted by the clock, so that each test run tries other moments.
    let shift = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .unwrap()
        .subsec_nanos() as f64
        / 1e9;
    let strategies = skill_babbling::strategies::StrategyKind::ALL;
    let mut mid_run = 0;
    for (k, strategy) in strategies.iter().enumerate() {
        let strategy = strategy.name();
        let reference = tmp(&format!("sigkill-ref-{strategy}"));
        let r = bin().args(args(&reference, strategy)).output().unwrap();
        assert!(r.status.success(), "{strategy}: {}", stderr(&r));
        // The episode after which the kill comes (the log is flushed every 20 episodes), so
        // that the moments spread over the run however loaded the machine is.
        let spread = (episodes - 40) as f64;
        let after = 20 + (((k as f64 + shift) / strategies.len() as f64) * spread) as usize;
        let at = format!("{strategy}, episode {after}+");
        let dir = tmp(&format!("sigkill-{k}"));
        let args = args(&dir, strategy);
        let mut child = spawn_quiet(&args.iter().map(String::as_str).collect::<Vec<_>>());
        let log = dir.join("episodes.jsonl");
        while child.try_wait().unwrap().is_none()
            && std::fs::read(&log).map_or(0, |b| b.iter().filter(|&&c| c == b'\n').count()) < after
        {
            std::thread::sleep(std::time::Duration::from_millis(1));
        }
        let _ = child.kill();
        let _ = child.wait();
        if let Ok(text) = std::fs::read_to_string(dir.join("checkpoint.json")) {
            let c: serde_json::Value = serde_json::from_str(&text).expect("a whole checkpoint");
            let e = c["state"]["episode"].as_u64().unwrap();
            mid_run += usize::from(e > 0 && e < episodes);
        }
        let mut tries = 0;
        while !dir.join("summary.json").exists() {
            tries += 1;
            assert!(
                tries <= 3,
                "kill at {at:?}: no finished run after 3 resumes"
            );
            let r = run(&[
                "run",
                "planar-arm",
                "--out",
                dir.to_str().unwrap(),
                "--resume",
            ]);
            assert!(
                r.status.success(),
                "resume after a kill at {at:?}: {}",
                stderr(&r)
            );
        }
        assert_eq!(
            episodes_without_timing(&dir),
            episodes_without_timing(&reference),
            "kill at {at:?}"
        );
        assert_eq!(final_eval(&dir), final_eval(&reference), "kill at {at:?}");
        std::fs::remove_dir_all(&dir).unwrap();
        std::fs::remove_dir_all(&reference).unwrap();
    }
    // Most kills land after a checkpoint and before the end (one may come too late).
    assert!(
        mid_run + 2 >= strategies.len(),
        "only {mid_run} of {} kills fell between checkpoints",
        strategies.len()
    );
    std::fs::remove_file(&config).unwrap();
}

/// A disk that fills up under a run (the checkpoint's write fails with ENOSPC, through a link
/// to `/dev/full`) stops it with one clear error; the last good checkpoint and no temporary
/// file remain, and once there is room again `--resume` finishes it as if nothing happened.
#[cfg(target_os = "linux")]
#[test]
fn a_full_disk_stops_the_run_cleanly_and_it_resumes() {
    let (a, b) = (tmp("full-a"), tmp("full-b"));
    let (sa, sb) = (a.to_str().unwrap(), b.to_str().unwrap());
    let small = ["run", "planar-arm", "--dof", "3", "--episodes"];
    let r = run(&[&small[..], &["200", "--out", sa]].concat());
    assert!(r.status.success(), "{}", stderr(&r));
    let before = std::fs::read(a.join("checkpoint.json")).unwrap();
    std::os::unix::fs::symlink("/dev/full", a.join(".checkpoint.json.tmp")).unwrap();
    let r = run(&[
        "run",
        "planar-arm",
        "--out",
        sa,
        "--resume",
        "--episodes",
        "400",
    ]);
    assert_rejected(
        &r,
        &[
            "cannot write",
            ".checkpoint.json.tmp",
            "No space left on device",
        ],
    );
    assert_eq!(
        stderr(&r).matches("No space left").count(),
        1,
        "{}",
        stderr(&r)
    );
    assert_eq!(std::fs::read(a.join("checkpoint.json")).unwrap(), before);
    assert!(std::fs::symlink_metadata(a.join(".checkpoint.json.tmp")).is_err());
    let r = run(&[
        "run",
        "planar-arm",
        "--out",
        sa,
        "--resume",
        "--episodes",
        "400",
    ]);
    assert!(r.status.success(), "{}", stderr(&r));
    let r = run(&[&small[..], &["400", "--out", sb]].concat());
    assert!(r.status.success(), "{}", stderr(&r));
    assert_eq!(episodes_without_timing(&a), episodes_without_timing(&b));
    std::fs::remove_dir_all(&a).unwrap();
    std::fs::remove_dir_all(&b).unwrap();
}

#[test]
fn resumed_run_equals_an_uninterrupted_one() {
    let (a, b) = (tmp("resume-a"), tmp("resume-b"));
    let (sa, sb) = (a.to_str().unwrap(), b.to_str().unwrap());
    assert!(
        run(&["run", "arm-height", "--episodes", "7", "--out", sa])
            .status
            .success()
    );
    let r = run(&[
        "run",
        "arm-height",
        "--episodes",
        "12",
        "--out",
        sa,
        "--resume",
    ]);
    assert!(r.status.success(), "{}", stderr(&r));
    assert!(
        run(&["run", "arm-height", "--episodes", "12", "--out", sb])
            .status
            .success()
    );
    assert_eq!(episodes_without_timing(&a), episodes_without_timing(&b));
    assert_rejected(&run(&["run", "arm-height", "--resume"]), &["--out"]);
    assert_rejected(
        &run(&["run", "arm-height", "--out", sa, "--resume", "--seed", "4"]),
        &["--seed"],
    );
    std::fs::remove_dir_all(&a).unwrap();
    std::fs::remove_dir_all(&b).unwrap();
}

#[test]
fn bad_settings_are_rejected_before_anything_runs() {
    let dir = tmp("bad-settings");
    std::fs::create_dir_all(&dir).unwrap();
    let out = dir.join("out");
    let cases: &[(&str, &[&str])] = &[
        ("gamma = 0.0", &["gamma", "0", "[1e-9, 1e9]"]),
        ("gamma = 1e300", &["gamma", "[1e-9, 1e9]"]),
        ("sigma_act = 1e300", &["sigma_act", "[0, 1e9]"]),
        ("gamma = -0.5", &["gamma", "-0.5"]),
        ("rollouts = 0", &["rollouts", "[1, 100000]"]),
        ("sigma_act = -0.1", &["sigma_act", "-0.1", "[0, 1e9]"]),
        ("sigma_task = nan", &["sigma_task", "NaN"]),
        ("dof = 0", &["dof", "[2, 1000]"]),
        ("dof = 1", &["`dof` = 1", "[2, 1000]"]),
        ("[elm]\nhidden = 0", &["elm.hidden"]),
        (
            "[elm]\nforgetting = 1.5",
            &["elm.forgetting", "[0.9999, 1]"],
        ),
        (
            "[elm]\nforgetting = 0.99",
            &["elm.forgetting", "[0.9999, 1]"],
        ),
        ("[elm]\nepsilon = 1e-300", &["elm.epsilon", "[1e-10, 1e10]"]),
        ("[elm]\nhidden = 1000000000", &["elm.hidden", "20000"]),
        ("[llm]\nradius = 1e-300", &["llm.radius"]),
        ("[hybrid]\nradius = 0.0", &["hybrid.radius"]),
        ("[hybrid]\ncutoff = 100.0", &["hybrid.cutoff", "[1, 40]"]),
        ("[hybrid]\ngate = \"sometimes\"", &["gate", "elm-share"]),
        ("rollouts = 9223372036854775807", &["rollouts", "100000"]),
        ("[elm]\nepsilon = -1.0", &["elm.epsilon"]),
        ("gama = 0.1", &["unknown field", "gama"]),
        ("[elm]\nhiden = 10", &["unknown field", "hiden"]),
        ("gamma = \"big\"", &["gamma"]),
        ("experiment = \"arm-height\"", &["arm-height"]),
        ("plateau = 0", &["plateau", "0"]),
        ("plateau = -2", &["plateau", "-2"]),
        ("keep_best = 3", &["keep_best"]),
    ];
    for (i, (text, needles)) in cases.iter().enumerate() {
        let file = dir.join(format!("c{i}.toml"));
        std::fs::write(&file, text).unwrap();
        let o = run(&[
            "run",
            "planar-arm",
            "--config",
            file.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ]);
        assert_rejected(&o, needles);
        assert!(!out.exists(), "`{text}` left an output folder behind");
    }
    assert_rejected(
        &run(&[
            "run",
            "planar-arm",
            "--dof",
            "0",
            "--out",
            out.to_str().unwrap(),
        ]),
        &["dof"],
    );
    assert_rejected(
        &run(&[
            "run",
            "arm-height",
            "--dof",
            "4",
            "--out",
            out.to_str().unwrap(),
        ]),
        &["dof"],
    );
    // Each setting of the via-point task under its own name; nothing switched off in silence.
    let via_cases: &[(&str, &[&str])] = &[
        (
            "[via]
smoothing = 1000000",
            &["via.smoothing", "[0, 30]"],
        ),
        (
            "[via]
jerk_alpha = inf",
            &["via.jerk_alpha", "inf"],
        ),
        (
            "[via]
jerk_alpha = -1.0",
            &["via.jerk_alpha", "-1"],
        ),
        (
            "[via]
jerk_alpha = nan",
            &["via.jerk_alpha", "NaN"],
        ),
        (
            "[via]
region_radius = -1.0",
            &["via.region_radius"],
        ),
        (
            "[via]
demo = 99",
            &["via.demo", "99", "lasa_shape"],
        ),
    ];
    for (i, (text, needles)) in via_cases.iter().enumerate() {
        let file = dir.join(format!("v{i}.toml"));
        std::fs::write(&file, text).unwrap();
        let o = run(&[
            "run",
            "via-points",
            "--config",
            file.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ]);
        assert_rejected(&o, needles);
        assert!(!out.exists(), "`{text}` left an output folder behind");
    }
    let o = run(&[
        "run",
        "via-points",
        "--demo",
        "99",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_rejected(&o, &["via.demo", "99"]);
    let o = run(&[
        "run",
        "planar-arm",
        "--dof",
        "-1",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_rejected(&o, &["--dof", "-1"]);
    let o = run(&[
        "run",
        "planar-arm",
        "--learner",
        "elm,llm",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_rejected(&o, &["--learner", "trials"]);
    let o = run(&[
        "trials",
        "planar-arm",
        "--seed",
        "18446744073709551615",
        "--trials",
        "2",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_rejected(&o, &["seed", "18446744073709551614"]);
    assert!(
        !out.exists(),
        "a rejected seed left an output folder behind"
    );
    let o = run(&[
        "run",
        "planar-arm",
        "--threads",
        "100000",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_rejected(&o, &["--threads", "100000", "[1, 1024]"]);
    let o = run(&[
        "trials",
        "planar-arm",
        "--jobs",
        "0",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_rejected(&o, &["jobs", "[1, 1024]"]);
    assert_rejected(
        &run(&[
            "run",
            "planar-arm",
            "--config",
            dir.join("missing.toml").to_str().unwrap(),
        ]),
        &["missing.toml"],
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn bad_queries_are_rejected() {
    let out = tmp("bad-query");
    let s = out.to_str().unwrap();
    assert_rejected(&run(&["query", s, "--target", "0.1"]), &["no saved skill"]);
    assert!(
        run(&["run", "arm-height", "--episodes", "2", "--out", s])
            .status
            .success()
    );
    assert_rejected(
        &run(&["query", s, "--target", "0.1,0.2"]),
        &["2 value(s)", "takes 1"],
    );
    assert_rejected(
        &run(&["query", s, "--target", "abc"]),
        &["abc", "not a number"],
    );
    assert_rejected(&run(&["query", s, "--target", "inf"]), &["finite"]);
    assert!(run(&["query", s, "--target", "-0.3"]).status.success());
    let skill = out.join("skill.json");
    let text = std::fs::read_to_string(&skill).unwrap();
    std::fs::write(&skill, &text[..text.len() / 2]).unwrap();
    assert_rejected(
        &run(&["query", s, "--target", "0.1"]),
        &["not a valid skill file"],
    );
    std::fs::write(&skill, text.replace("\"arm-height\"", "\"planar-arm\"")).unwrap();
    assert_rejected(&run(&["query", s, "--target", "0.1"]), &["corrupt"]);
    std::fs::remove_dir_all(&out).unwrap();
}

#[test]
fn trials_scaling_and_plots_from_saved_results() {
    let dir = tmp("study");
    let s = dir.to_str().unwrap();
    let trials = dir.join("trials");
    let o = run(&[
        "trials",
        "planar-arm",
        "--trials",
        "3",
        "--episodes",
        "30",
        "--learner",
        "elm,llm,hybrid",
        "--jobs",
        "2",
        "--out",
        trials.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    for l in ["elm", "llm", "hybrid"] {
        for f in [
            "aggregate.json",
            "aggregate.csv",
            "trial-01/summary.json",
            "trial-03/skill.json",
        ] {
            assert!(trials.join(l).join(f).exists(), "{l}/{f} missing");
        }
    }
    let csv = std::fs::read_to_string(trials.join("elm/aggregate.csv")).unwrap();
    assert!(
        csv.lines()
            .any(|l| l.starts_with("elm,30,margin5cm.coverage,")),
        "{csv}"
    );
    assert!(
        csv.lines()
            .any(|l| l.starts_with("elm,30,workspace_coverage,")),
        "{csv}"
    );
    // The seeds follow from the base seed: trial 2 of base 1 is seed 2.
    let settings = std::fs::read_to_string(trials.join("elm/trial-02/settings.toml")).unwrap();
    assert!(
        settings.contains("seed = 2") && settings.contains("learner = \"elm\""),
        "{settings}"
    );

    let scaling = dir.join("scaling");
    let o = run(&[
        "scaling",
        "--dof",
        "3,5",
        "--trials",
        "2",
        "--episodes",
        "60",
        "--learner",
        "elm,hybrid",
        "--out",
        scaling.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let study: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(scaling.join("scaling.json")).unwrap())
            .unwrap();
    assert_eq!(study["learners"][0]["dofs"].as_array().unwrap().len(), 2);
    assert_eq!(study["learners"][1]["learner"], "hybrid");

    let height = dir.join("height");
    assert!(
        run(&[
            "run",
            "arm-height",
            "--episodes",
            "3",
            "--out",
            height.to_str().unwrap()
        ])
        .status
        .success()
    );

    let figs = dir.join("figs");
    let o = run(&[
        "plot",
        trials.to_str().unwrap(),
        scaling.to_str().unwrap(),
        height.to_str().unwrap(),
        "--out",
        figs.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    for f in [
        "fig5-6-error-coverage",
        "fig7-scaling",
        "fig8-postures",
        "fig3-4-height-elbow-up",
    ] {
        for ext in ["svg", "png"] {
            let path = figs.join(format!("{f}.{ext}"));
            let len = std::fs::metadata(&path).map(|m| m.len()).unwrap_or(0);
            assert!(len > 1000, "{} missing or empty", path.display());
        }
    }
    let svg = std::fs::read_to_string(figs.join("fig5-6-error-coverage.svg")).unwrap();
    assert!(
        svg.contains("ELM")
            && svg.contains("LLM")
            && svg.contains("HYBRID")
            && svg.contains("episode"),
        "legend or axis missing"
    );
    let svg = std::fs::read_to_string(figs.join("fig7-scaling.svg")).unwrap();
    assert!(
        svg.contains("HYBRID"),
        "the hybrid's series missing from Fig. 7"
    );
    assert_rejected(&run(&["plot", s]), &["nothing to plot"]);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn via_points_run_query_and_figures() {
    let dir = tmp("via");
    let runs: Vec<PathBuf> = ["arc", "s"].iter().map(|s| dir.join(s)).collect();
    for (shape, out) in ["arc", "s"].iter().zip(&runs) {
        let o = run(&[
            "run",
            "via-points",
            "--shape",
            shape,
            "--episodes",
            "60",
            "--out",
            out.to_str().unwrap(),
        ]);
        assert!(o.status.success(), "{}", stderr(&o));
        let settings = std::fs::read_to_string(out.join("settings.toml")).unwrap();
        let v = if *shape == "arc" { 1 } else { 2 };
        assert!(settings.contains(&format!("count = {v}")), "{settings}");
        assert!(
            settings.contains(&format!("input_range = {}", 2.0 / v as f64)),
            "ELM input range 2/V: {settings}"
        );
    }
    let text = std::fs::read_to_string(runs[1].join("episodes.jsonl")).unwrap();
    let v: serde_json::Value = text
        .lines()
        .map(|l| serde_json::from_str::<serde_json::Value>(l).unwrap())
        .rfind(|v| v["evaluation"].is_object())
        .unwrap();
    let set = &v["evaluation"]["sets"][0];
    assert_eq!(set["name"], "via2x5");
    assert_eq!(set["error"]["count"], 25);
    assert!(set["error"]["mean"].as_f64().unwrap() < 0.02, "{set}");
    assert!(
        set["rollout_metrics"]["relative_jerk"].as_f64().unwrap() > 0.5,
        "relative jerk missing: {set}"
    );
    let q = run(&[
        "query",
        runs[1].to_str().unwrap(),
        "--target",
        "-0.75,0.4,-0.25,-0.4",
        "--json",
    ]);
    assert!(q.status.success(), "{}", stderr(&q));
    let a: serde_json::Value = serde_json::from_str(&stdout(&q)).unwrap();
    assert_eq!(a["action"].as_array().unwrap().len(), 20);
    assert_rejected(
        &run(&["query", runs[1].to_str().unwrap(), "--target", "0.1,0.2"]),
        &["takes 4"],
    );
    assert_rejected(
        &run(&[
            "run",
            "via-points",
            "--shape",
            "w",
            "--out",
            dir.join("x").to_str().unwrap(),
        ]),
        &["shape", "arc"],
    );
    assert_rejected(
        &run(&[
            "run",
            "via-points",
            "--lasa-dir",
            dir.join("none").to_str().unwrap(),
            "--lasa-shape",
            "Angle",
        ]),
        &["fetch-lasa.sh"],
    );
    assert_rejected(
        &run(&["run", "planar-arm", "--shape", "s"]),
        &["via-points only"],
    );
    let figs = dir.join("figs");
    let o = run(&[
        "plot",
        runs[0].to_str().unwrap(),
        runs[1].to_str().unwrap(),
        "--out",
        figs.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    for f in ["fig9-via-demonstrations", "fig10-via-motions"] {
        assert!(
            figs.join(format!("{f}.svg")).exists() && figs.join(format!("{f}.png")).exists(),
            "{f}"
        );
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn bin_picking_run_baseline_and_queries() {
    let dir = tmp("bin");
    let d = dir.to_str().unwrap();
    let config = tmp("bin-config.toml");
    std::fs::write(&config, "eval_every = 20\n").unwrap();
    let o = run(&[
        "run",
        "bin-picking",
        "--episodes",
        "40",
        "--out",
        d,
        "--config",
        config.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let out = stdout(&o);
    assert!(out.contains("collision-free motions"), "{out}");
    assert!(out.contains("baseline: collision-free motions"), "{out}");
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap();
    let set = &summary["final_evaluation"]["sets"][0];
    assert_eq!(set["name"], "bin4x4x4");
    assert_eq!(set["error"]["count"], 64);
    let free = set["rollout_metrics"]["collision_free"].as_f64().unwrap();
    assert!((0.0..=1.0).contains(&free));
    let base = summary["baseline_evaluation"]["sets"][0]["rollout_metrics"]["collision_free"]
        .as_f64()
        .unwrap();
    // The naive IK baseline collides in the transit for many targets.
    assert!(base < 0.5, "baseline collision-free share {base}");
    assert!(dir.join("baseline.json").exists());
    let settings = std::fs::read_to_string(dir.join("settings.toml")).unwrap();
    assert!(settings.contains("[elm.input_scaling]"), "{settings}");

    // Inside the bin: near the demonstration's goal, explored in the first episodes.
    let o = run(&["query", d, "--target", "0.48,0,0.16", "--json"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let a: serde_json::Value = serde_json::from_str(&stdout(&o)).unwrap();
    assert_eq!(a["action"].as_array().unwrap().len(), 77);
    assert_eq!(a["inside_workspace"], true);
    // Far outside the bin: reported as unexplored.
    let o = run(&["query", d, "--target", "0.9,0.4,0.6"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stdout(&o).contains("OUTSIDE"), "{}", stdout(&o));
    // Postures: a valid one answers, bad ones are errors that name the problem.
    let o = run(&["query", d, "--posture", "0,0.5,0,-1.2,0,0.8,0", "--json"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let p: serde_json::Value = serde_json::from_str(&stdout(&o)).unwrap();
    assert_eq!(p["tool_point"].as_array().unwrap().len(), 3);
    assert_rejected(
        &run(&["query", d, "--posture", "0,0.5,0"]),
        &["joint vector", "7"],
    );
    assert_rejected(
        &run(&["query", d, "--posture", "0,0.5,0,-1.2,0,0.8,4"]),
        &["joint 7", "4"],
    );
    assert_rejected(
        &run(&["query", d, "--posture", "0,0.5,x,-1.2,0,0.8,0"]),
        &["--posture", "x"],
    );
    let _ = std::fs::remove_dir_all(&dir);
    let _ = std::fs::remove_file(&config);
}

/// The rows of a reproduction's `reproduce.json`, and every study's trial statistics.
fn reproduction_results(dir: &Path) -> (serde_json::Value, Vec<(PathBuf, String)>) {
    let r: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("reproduce.json")).unwrap())
            .unwrap();
    let mut aggregates = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                stack.push(p);
            } else if p.file_name().is_some_and(|n| n == "aggregate.json") {
                let rel = p.strip_prefix(dir).unwrap().to_path_buf();
                aggregates.push((rel, std::fs::read_to_string(&p).unwrap()));
            }
        }
    }
    aggregates.sort();
    (r["rows"].clone(), aggregates)
}

/// `reproduce --quick` runs every study of the paper, draws every figure and writes both
/// reports; stopped by a Ctrl-C in its middle and resumed, it gives the same numbers as an
/// uninterrupted run.
#[test]
fn reproduce_writes_the_report_and_resumes_after_ctrl_c() {
    let (a, b) = (tmp("reproduce-a"), tmp("reproduce-b"));
    let (sa, sb) = (a.to_str().unwrap(), b.to_str().unwrap());
    let r = run(&["reproduce", "--quick", "--no-lasa", "--out", sa]);
    assert!(r.status.success(), "{}", stderr(&r));
    let md = std::fs::read_to_string(a.join("REPORT.md")).unwrap();
    for needle in [
        "## Sect. 4.1",
        "## Sect. 4.2",
        "## Sect. 4.3",
        "## Sect. 5.2",
        "## Sect. 5.3",
        "1.84 cm (one run)",
        "| 17 % |",
        "## Where this implementation differs from the paper",
        "## Time and memory per study",
        "Not run: `via-lasa-angle`",
    ] {
        assert!(md.contains(needle), "`{needle}` missing from REPORT.md");
    }
    assert!(!md.contains("NaN"), "{md}");
    let html = std::fs::read_to_string(a.join("report.html")).unwrap();
    // Figs. 3/4 (two starts), 5/6, 7, 8, 9, 10, 11, 12, 13 and 14, embedded.
    assert_eq!(html.matches("src=\"data:image/png;base64,").count(), 11);
    assert!(html.contains("<table>"));
    let rows = reproduction_results(&a).0;
    assert!(rows.as_array().unwrap().len() > 20, "{rows}");

    // A second run into the same folder is refused; --resume keeps what is there.
    let again = run(&["reproduce", "--quick", "--no-lasa", "--out", sa]);
    assert_rejected(
        &again,
        &["already holds a reproduction", "--resume", "--force"],
    );

    let mut child = bin()
        .args(["reproduce", "--quick", "--no-lasa", "--out", sb])
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    let started = std::time::Instant::now();
    // Stop it in the scaling study, after some of its trials have checkpointed.
    while !b
        .join("scaling/llm/dof10/trial-01/checkpoint.json")
        .exists()
    {
        assert!(
            started.elapsed().as_secs() < 120,
            "no scaling checkpoint after 120 s"
        );
        std::thread::sleep(std::time::Duration::from_millis(10));
    }
    ctrl_c(&child);
    let status = wait_at_most(&mut child, std::time::Duration::from_secs(60), "reproduce");
    assert_eq!(status.code(), Some(130), "exit status {status:?}");
    assert!(!b.join("reproduce.json").exists());
    let r = run(&["reproduce", "--quick", "--no-lasa", "--out", sb, "--resume"]);
    assert!(r.status.success(), "{}", stderr(&r));
    assert_eq!(reproduction_results(&a), reproduction_results(&b));
    std::fs::remove_dir_all(&a).unwrap();
    std::fs::remove_dir_all(&b).unwrap();
}

/// The fifth task, registered with one line: run, trials, query and its flags and settings
/// errors, all through the registry.
#[test]
fn lwr_reach_runs_trials_and_answers_queries() {
    let o = run(&["tasks"]);
    assert!(o.status.success(), "{}", stderr(&o));
    for name in [
        "arm-height",
        "planar-arm",
        "via-points",
        "bin-picking",
        "lwr-reach",
    ] {
        assert!(stdout(&o).contains(name), "{}", stdout(&o));
    }
    let dir = tmp("lwr-reach");
    let d = dir.to_str().unwrap();
    let o = run(&["run", "lwr-reach", "--episodes", "60", "--out", d]);
    assert!(o.status.success(), "{}", stderr(&o));
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["experiment"], "lwr-reach");
    assert_eq!(summary["episodes"], 60);
    let o = run(&["query", d, "--target", "0.5,0.0,0.2", "--json"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let a: serde_json::Value = serde_json::from_str(&stdout(&o)).unwrap();
    assert_eq!(a["action"].as_array().unwrap().len(), 7);
    assert_eq!(a["reached"].as_array().unwrap().len(), 3);
    assert!(a["error"].as_f64().unwrap() < 0.2, "{a}");
    // A planar-arm flag and another task's settings are refused, naming them.
    assert_rejected(
        &run(&["run", "lwr-reach", "--dof", "3", "--out", d, "--force"]),
        &["--dof", "planar-arm"],
    );
    assert_rejected(
        &run(&[
            "run",
            "lwr-reach",
            "--set",
            "reach.grid_spacing=5",
            "--force",
        ]),
        &["reach.grid_spacing", "5"],
    );
    assert_rejected(
        &run(&["query", d, "--posture", "0,0,0,0,0,0,0"]),
        &["posture", "lwr-reach"],
    );
    let t = tmp("lwr-reach-trials");
    let o = run(&[
        "trials",
        "lwr-reach",
        "--trials",
        "2",
        "--episodes",
        "30",
        "--out",
        t.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(t.join("aggregate.json").exists());
    let _ = std::fs::remove_dir_all(&dir);
    let _ = std::fs::remove_dir_all(&t);
}

/// `benchmark.json` without its timings, which no two runs share.
fn benchmark_numbers(dir: &Path) -> serde_json::Value {
    let mut v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("benchmark.json")).unwrap())
            .unwrap();
    for t in v["tasks"].as_array_mut().unwrap() {
        for c in t["cells"].as_array_mut().unwrap() {
            if let Some(r) = c.get_mut("result").and_then(|r| r.as_object_mut()) {
                r.remove("algorithm_us_per_rollout");
                r.remove("plant_us_per_rollout");
            }
        }
    }
    v
}

#[test]
fn benchmark_killed_or_stopped_resumes_to_the_same_numbers() {
    let small = [
        "benchmark",
        "--quick",
        "--budget",
        "1000",
        "--trials",
        "2",
        "--strategy",
        "skill-babbling,goal-babbling,sagg-riac",
        "--tasks",
        "arm7-paper-clean-around",
        "--jobs",
        "2",
        "--out",
    ];
    let reference = tmp("bench-ref");
    let r = run(&[&small[..], &[reference.to_str().unwrap()]].concat());
    assert!(r.status.success(), "{}", stderr(&r));
    assert!(
        stdout(&r).contains("arm7-paper-clean-around: "),
        "{}",
        stdout(&r)
    );
    for f in ["benchmark.json", "benchmark.md", "benchmark.html"] {
        assert!(reference.join(f).exists(), "{f}");
    }
    let cells = reference.join("arm7-paper-clean-around");
    // SIGKILL once a later cell has begun, then Ctrl-C once the last has; each resumed.
    let cut = tmp("bench-cut");
    let sc = cut.to_str().unwrap();
    let mut child = spawn_quiet(&[&small[..], &[sc]].concat());
    wait_for_file(
        &cut.join("arm7-paper-clean-around/goal-babbling/hybrid/trial-01/episodes.jsonl"),
        120,
    );
    let _ = child.kill();
    let _ = child.wait();
    assert!(!cut.join("benchmark.json").exists());
    let r = run(&["benchmark", "--out", sc, "--resume", "--budget", "10"]);
    assert_rejected(&r, &["--resume", "--budget"]);
    let mut child = bin()
        .args(["benchmark", "--out", sc, "--resume"])
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    // Once it has claimed the folder (its pid in the marker), its Ctrl-C handler is set.
    let marker = cut.join(".skill-babbling");
    let pid = format!("pid {}", child.id());
    let started = std::time::Instant::now();
    while !std::fs::read_to_string(&marker).is_ok_and(|m| m.contains(&pid)) {
        assert!(
            started.elapsed().as_secs() < 60,
            "the resume never claimed its folder"
        );
        std::thread::sleep(std::time::Duration::from_millis(1));
    }
    ctrl_c(&child);
    let status = wait_at_most(
        &mut child,
        std::time::Duration::from_secs(60),
        "a benchmark after Ctrl-C",
    );
    // It may have finished before the signal came; then it says nothing of a resume.
    if status.code() == Some(130) {
        let mut out = String::new();
        std::io::Read::read_to_string(child.stdout.as_mut().unwrap(), &mut out).unwrap();
        assert!(out.contains("--resume"), "{out}");
    } else {
        let mut err = String::new();
        std::io::Read::read_to_string(child.stderr.as_mut().unwrap(), &mut err).unwrap();
        assert!(status.success(), "{status:?}: {err}");
    }
    let r = run(&["benchmark", "--out", sc, "--resume"]);
    assert!(r.status.success(), "{}", stderr(&r));
    assert_eq!(benchmark_numbers(&cut), benchmark_numbers(&reference));
    // A new benchmark in a used folder is refused; `plot` redraws the page.
    let r = run(&[&small[..], &[sc]].concat());
    assert_rejected(&r, &["--resume", "--force"]);
    let r = run(&["plot", reference.to_str().unwrap()]);
    assert!(r.status.success(), "{}", stderr(&r));
    assert!(cells.join("sagg-riac/hybrid/aggregate.json").exists());
    for dir in [reference, cut] {
        std::fs::remove_dir_all(dir).unwrap();
    }
}

#[test]
fn bad_benchmark_options_are_rejected_before_anything_runs() {
    let out = tmp("bench-bad");
    let so = out.to_str().unwrap();
    for (args, needles) in [
        (vec!["--budget", "0"], vec!["budget", "0", "[1, "]),
        (vec!["--trials", "0"], vec!["trials", "0"]),
        (
            vec!["--tasks", "arm3"],
            vec!["tasks", "arm3", "arm7-paper-clean-around"],
        ),
        (vec!["--jobs", "0"], vec!["jobs", "0"]),
        (vec!["--budget", "-3"], vec!["-3"]),
    ] {
        let r = run(&[&["benchmark", "--quick", "--out", so][..], &args[..]].concat());
        assert_rejected(&r, &needles);
    }
    let r = run(&["benchmark", "--quick", "--strategy", "nope", "--out", so]);
    assert_rejected(&r, &["nope", "skill-babbling"]);
    let r = run(&["benchmark", "--out", so, "--resume"]);
    assert_rejected(&r, &["benchmark-plan.json"]);
    assert!(!out.exists(), "a refused benchmark writes nothing");
    let _ = std::fs::remove_dir_all(&out);
}

#[test]
fn a_run_keeps_its_best_skill_and_stops_on_a_plateau() {
    let out = tmp("keep-best");
    let so = out.to_str().unwrap();
    let r = run(&[
        "run",
        "planar-arm",
        "--dof",
        "3",
        "--episodes",
        "3000",
        "--plateau",
        "2",
        "--keep-best",
        "--out",
        so,
    ]);
    assert!(r.status.success(), "{}", stderr(&r));
    let s: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(s["stop_reason"], "plateau", "{s}");
    assert_eq!(s["skill_episode"], s["best_evaluation"]["episode"]);
    assert!(
        stdout(&r).contains("skill.json holds the model of episode"),
        "{}",
        stdout(&r)
    );
    // A resume keeps the run's own settings.
    let r = run(&[
        "run",
        "planar-arm",
        "--out",
        so,
        "--resume",
        "--plateau",
        "5",
    ]);
    assert_rejected(&r, &["--resume", "--plateau"]);
    let r = run(&["run", "planar-arm", "--plateau", "0", "--out", so]);
    assert_rejected(&r, &["plateau", "0"]);
    std::fs::remove_dir_all(&out).unwrap();
}
