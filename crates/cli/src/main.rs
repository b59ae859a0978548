//! `skill-babbling`: runs the experiments of Reinhart (2017) and queries learned skills.

mod config;
mod files;
mod learner;
mod plot;
mod plot_bin;
mod run;
mod scaling;
mod skill;
mod task;
mod trials;

use anyhow::{Context, Result, bail};
use clap::{Args, Parser, Subcommand};
use config::{Config, Experiment};
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

#[derive(Parser)]
#[command(
    name = "skill-babbling",
    version,
    about = "Skill babbling: autonomous exploration of motor skills (Reinhart 2017)"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

/// The settings of an experiment: its preset, a TOML file and flags, in that order.
#[derive(Args)]
struct Settings {
    /// The experiment.
    experiment: Experiment,
    /// TOML file overriding the preset's settings (see `skill-babbling preset`).
    #[arg(long)]
    config: Option<PathBuf>,
    /// Number of joints (planar-arm).
    #[arg(long)]
    dof: Option<usize>,
    /// Episode budget.
    #[arg(long)]
    episodes: Option<u64>,
    /// Seed of the run's random stream (for trials: of the first trial).
    #[arg(long)]
    seed: Option<u64>,
    /// Inverse-model learner: elm or llm (trials: a comma-separated list, e.g. elm,llm).
    #[arg(long, value_delimiter = ',')]
    learner: Vec<config::LearnerKind>,
    /// Built-in demonstration of via-points: arc, s or m.
    #[arg(long)]
    shape: Option<String>,
    /// Folder of the LASA data set's MAT files (via-points; see scripts/fetch-lasa.sh).
    #[arg(long)]
    lasa_dir: Option<PathBuf>,
    /// LASA shape, e.g. Angle, Sshape or WShape (via-points).
    #[arg(long)]
    lasa_shape: Option<String>,
    /// Which demonstration of the LASA shape (0-6).
    #[arg(long)]
    demo: Option<usize>,
    /// Mirror the demonstration (y → −y), e.g. to turn LASA's WShape into the paper's M.
    #[arg(long)]
    mirror: bool,
}

/// Where results go and whether to continue.
#[derive(Args)]
struct Output {
    /// Output folder [default: runs/EXPERIMENT-...].
    #[arg(long)]
    out: Option<PathBuf>,
    /// Continue the run(s) in --out from the last checkpoint (--episodes may raise the budget).
    #[arg(long)]
    resume: bool,
    /// Overwrite finished results in --out.
    #[arg(long)]
    force: bool,
}

#[derive(Subcommand)]
enum Command {
    /// Run one experiment with the paper's settings (override them with --config or flags).
    Run {
        #[command(flatten)]
        settings: Settings,
        #[command(flatten)]
        output: Output,
        /// Worker threads for parallel rollouts [default: all cores].
        #[arg(long)]
        threads: Option<usize>,
    },
    /// Run independent trials of one experiment (seeds S, S+1, ...) and their statistics.
    Trials {
        #[command(flatten)]
        settings: Settings,
        #[command(flatten)]
        output: Output,
        /// Number of trials.
        #[arg(long, default_value_t = 10)]
        trials: usize,
        /// Trials run at once [default: all cores].
        #[arg(long)]
        jobs: Option<usize>,
    },
    /// The scaling study of Sect. 4.3 (Fig. 7): trials of the planar arm for several numbers of
    /// joints and learners, with the episodes to 5 cm median error and to 80 % coverage.
    Scaling {
        /// Numbers of joints.
        #[arg(long, value_delimiter = ',', default_value = "10,20,30,40,50")]
        dof: Vec<usize>,
        /// Learners.
        #[arg(long, value_delimiter = ',', default_value = "elm,llm")]
        learner: Vec<config::LearnerKind>,
        /// Trials per point.
        #[arg(long, default_value_t = 10)]
        trials: usize,
        /// Episode budget of each trial.
        #[arg(long, default_value_t = 2000)]
        episodes: u64,
        /// Trials run at once [default: all cores].
        #[arg(long)]
        jobs: Option<usize>,
        /// TOML file overriding the planar-arm preset.
        #[arg(long)]
        config: Option<PathBuf>,
        /// Seed of the first trial.
        #[arg(long)]
        seed: Option<u64>,
        #[command(flatten)]
        output: Output,
    },
    /// Ask a saved skill for the action that reaches a target.
    Query {
        /// A run's output folder (holding skill.json).
        dir: PathBuf,
        /// The target, comma-separated (e.g. 0.5,0.3 for the planar arm, 0.45,0.05,0.1 for
        /// bin picking).
        #[arg(long, allow_hyphen_values = true, required_unless_present = "posture")]
        target: Option<String>,
        /// Instead of a target, a joint vector of the bin-picking robot (7 comma-separated
        /// angles in radians): where its tool is and whether it collides.
        #[arg(long, allow_hyphen_values = true, conflicts_with = "target")]
        posture: Option<String>,
        /// Print JSON instead of text.
        #[arg(long)]
        json: bool,
    },
    /// Draw the paper's figures (SVG and PNG) from saved results, without re-running anything.
    Plot {
        /// Result folders of `trials` (aggregate.json, or sub-folders per learner) or `scaling`.
        #[arg(required = true)]
        dirs: Vec<PathBuf>,
        /// Folder for the figures [default: the first DIR].
        #[arg(long)]
        out: Option<PathBuf>,
    },
    /// Print an experiment's preset settings as TOML (a starting point for --config).
    Preset {
        /// The experiment.
        experiment: Experiment,
    },
}

fn main() {
    if let Err(e) = real_main() {
        eprintln!("error: {e:#}");
        std::process::exit(2);
    }
}

impl Settings {
    /// The resolved settings of a new run.
    fn resolve(&self) -> Result<Config> {
        let mut c = Config::load(self.experiment, self.config.as_deref())?;
        if self.dof.is_some() {
            c.dof = self.dof;
            // σ_act follows the number of joints unless the file set it.
            if self.config.is_none() {
                c.sigma_act = None;
            }
        }
        if let Some(e) = self.episodes {
            c.episodes = e;
        }
        if let Some(s) = self.seed {
            c.seed = s;
        }
        if let Some(&l) = self.learner.first() {
            c.learner = l;
        }
        let via_flags = self.shape.is_some()
            || self.lasa_dir.is_some()
            || self.lasa_shape.is_some()
            || self.demo.is_some()
            || self.mirror;
        if via_flags {
            let Some(via) = c.via.as_mut() else {
                bail!(
                    "--shape, --lasa-dir, --lasa-shape, --demo and --mirror apply to via-points only"
                );
            };
            if let Some(s) = &self.shape {
                via.shape = s.clone();
                via.lasa_shape = None;
            }
            if let Some(d) = &self.lasa_dir {
                via.lasa_dir = Some(d.clone());
            }
            if let Some(s) = &self.lasa_shape {
                via.lasa_shape = Some(s.clone());
            }
            if let Some(d) = self.demo {
                via.demo = d;
            }
            via.mirror |= self.mirror;
            // The number of via points and σ_act follow the demonstration unless the file set them.
            if self.config.is_none() {
                via.count = None;
                c.sigma_act = None;
            }
        }
        c.resolve()
    }

    /// The settings saved in `dir` by an earlier run, for `--resume`.
    fn resume(&self, dir: &Path) -> Result<Config> {
        if self.config.is_some() || self.dof.is_some() || self.seed.is_some() {
            bail!(
                "--resume continues with the run's own settings: drop --config, --dof and --seed"
            );
        }
        let path = dir.join("settings.toml");
        let text = std::fs::read_to_string(&path)
            .with_context(|| format!("cannot resume: no {}", path.display()))?;
        let mut c = Config::from_toml(self.experiment, &text)
            .with_context(|| format!("invalid {}", path.display()))?;
        if let Some(e) = self.episodes {
            c.episodes = e;
        }
        c.resolve()
    }

    /// New or resumed settings, and the output folder (`default` when --out is absent).
    fn with_output(
        &self,
        output: &Output,
        default: impl FnOnce(&Config) -> PathBuf,
    ) -> Result<(Config, PathBuf)> {
        if output.resume {
            let Some(dir) = &output.out else {
                bail!("--resume needs --out DIR, the folder of the run to continue");
            };
            Ok((self.resume(dir)?, dir.clone()))
        } else {
            let c = self.resolve()?;
            let out = output.out.clone().unwrap_or_else(|| default(&c));
            Ok((c, out))
        }
    }
}

/// A flag that turns true on Ctrl-C, so that runs stop cleanly after their current episode.
fn stop_flag() -> Result<Arc<AtomicBool>> {
    let stop = Arc::new(AtomicBool::new(false));
    let flag = stop.clone();
    ctrlc::set_handler(move || flag.store(true, Ordering::Relaxed))
        .context("cannot install the Ctrl-C handler")?;
    Ok(stop)
}

fn real_main() -> Result<()> {
    match Cli::parse().command {
        Command::Run {
            settings,
            output,
            threads,
        } => {
            if let Some(t) = threads {
                if t == 0 {
                    bail!("invalid option --threads 0: must be at least 1");
                }
                rayon::ThreadPoolBuilder::new()
                    .num_threads(t)
                    .build_global()?;
            }
            let (config, out) =
                settings.with_output(&output, |c| PathBuf::from("runs").join(c.label()))?;
            let stop = stop_flag()?;
            let opts = run::RunOptions {
                out: out.clone(),
                resume: output.resume,
                force: output.force,
                stop: stop.clone(),
                shared_progress: None,
            };
            let summary = run::run(config, &opts)?;
            run::print_summary(&summary, &out);
            if stop.load(Ordering::Relaxed) {
                println!(
                    "  stopped by the user; continue with: skill-babbling run {} --out {} --resume",
                    settings.experiment.name(),
                    out.display()
                );
            }
            Ok(())
        }
        Command::Trials {
            settings,
            output,
            trials,
            jobs,
        } => {
            let (config, out) = settings.with_output(&output, |c| {
                let label = c.label();
                PathBuf::from("runs").join(format!(
                    "trials-{}",
                    label.rsplit_once("-seed").map_or(&*label, |(a, _)| a)
                ))
            })?;
            let stop = stop_flag()?;
            let jobs =
                jobs.unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()));
            // One set of trials per learner: in --out itself, or in a sub-folder per learner
            // when several are compared.
            let mut sets: Vec<(Config, PathBuf)> = Vec::new();
            if output.resume {
                for l in [config::LearnerKind::Elm, config::LearnerKind::Llm] {
                    let sub = out.join(l.name());
                    if sub.join("settings.toml").exists() {
                        sets.push((settings.resume(&sub)?, sub));
                    }
                }
            } else if settings.learner.len() > 1 {
                // The shared settings also at the top, so that `--resume` finds the experiment.
                std::fs::create_dir_all(&out)?;
                files::write_atomic(&out.join("settings.toml"), config.to_toml()?.as_bytes())?;
                for &l in &settings.learner {
                    sets.push((
                        Config {
                            learner: l,
                            ..config.clone()
                        }
                        .resolve()?,
                        out.join(l.name()),
                    ));
                }
            }
            if sets.is_empty() {
                sets.push((config, out.clone()));
            }
            for (config, dir) in sets {
                let opts = trials::TrialsOptions {
                    trials,
                    jobs,
                    out: dir.clone(),
                    resume: output.resume,
                    force: output.force,
                    stop: stop.clone(),
                };
                let aggregate = trials::run_trials(&config, &opts)?;
                trials::print_aggregate(&aggregate, &dir);
                if stop.load(Ordering::Relaxed) {
                    println!(
                        "  stopped by the user; continue with: skill-babbling trials {} --trials {trials} --out {} --resume",
                        settings.experiment.name(),
                        out.display()
                    );
                    break;
                }
            }
            Ok(())
        }
        Command::Scaling {
            dof,
            learner,
            trials,
            episodes,
            jobs,
            config,
            seed,
            output,
        } => {
            let mut base = Config::load(Experiment::PlanarArm, config.as_deref())?;
            base.episodes = episodes;
            if let Some(s) = seed {
                base.seed = s;
            }
            let base = base.resolve()?;
            let out = output
                .out
                .clone()
                .unwrap_or_else(|| PathBuf::from("runs").join("scaling"));
            let opts = trials::TrialsOptions {
                trials,
                jobs: jobs
                    .unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get())),
                out: out.clone(),
                resume: output.resume,
                force: output.force,
                stop: stop_flag()?,
            };
            let started = std::time::Instant::now();
            let s = scaling::run_scaling(&base, &dof, &learner, &opts)?;
            scaling::print_scaling(&s, &out);
            println!("  took {:.1} s", started.elapsed().as_secs_f64());
            Ok(())
        }
        Command::Query {
            dir,
            target,
            posture,
            json,
        } => {
            let skill = skill::Skill::load(&dir)?;
            if let Some(q) = posture {
                let answer = skill.posture(&skill::parse_values("--posture", &q)?)?;
                if json {
                    println!("{}", serde_json::to_string_pretty(&answer)?);
                } else {
                    skill::print_posture(&answer);
                }
                return Ok(());
            }
            let target = target.expect("clap requires --target without --posture");
            let answer = skill.query(&skill::parse_values("--target", &target)?)?;
            if json {
                println!("{}", serde_json::to_string_pretty(&answer)?);
            } else {
                skill::print_answer(&answer);
            }
            Ok(())
        }
        Command::Plot { dirs, out } => {
            let out = out.unwrap_or_else(|| dirs[0].clone());
            for f in plot::plot_all(&dirs, &out)? {
                println!("wrote {}", f.display());
            }
            Ok(())
        }
        Command::Preset { experiment } => {
            print!("{}", Config::preset(experiment).resolve()?.to_toml()?);
            Ok(())
        }
    }
}
