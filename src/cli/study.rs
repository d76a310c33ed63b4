//! `onsager study base | diffusivity | hydrodynamic | flow-near-tj [--resolution
//! default|paper] [--config FILE] [--t-end T] [--out DIR] [--jobs N]`: the studies
//! of spec §10 ([`crate::study`]) as one command each. Every member runs into its
//! own directory under `DIR/<study>/` (its configuration written there first, as
//! `onsager run --config` reads it), one or two at a time with a progress bar each;
//! a member whose run finished is reused, one that was interrupted resumes from its
//! checkpoint, and a directory holding a different member's configuration is
//! refused. Then the figures (PNG, with their numbers as CSV) and `summary.json`
//! (the members, their wall times, the scales and the figures) are written.

use std::fmt::Write;
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;
use std::time::Instant;

use clap::Args;
use indicatif::{MultiProgress, ProgressBar, ProgressDrawTarget, ProgressStyle};
use onsager_runtime::analysis::WettingScales;
use onsager_runtime::driver::{Progress, RunConfig, RunError};
use serde_json::json;

use super::run::{install_stop_handler, interface_report, STOP};
use super::{cli_error, find_model, CliError};
use crate::runtime::registry::ModelEntry;
use crate::study::figures::{self, Context, Figure, MemberRun};
use crate::study::{
    default_capillary_times, frame_count, member_config, members, EndTime, Member, Resolution,
    StudyKind, SweptParameters, PAPER_CONFIG,
};

/// Arguments of `onsager study`.
#[derive(Args, Debug)]
pub struct StudyArgs {
    /// Which study.
    #[arg(value_enum)]
    pub study: StudyKind,
    /// The members' mesh: the embedded default (0.5 nm) or the paper's (0.25 nm).
    #[arg(long, value_enum, default_value_t = Resolution::Default)]
    pub resolution: Resolution,
    /// A base configuration replacing the resolution's (e.g.
    /// configs/dissolutive_wetting_calibrated.toml merged into a run configuration).
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// End time of every member: `30tc` (capillary times) or seconds; default: the
    /// study's at this resolution (see `crate::study::default_capillary_times`).
    #[arg(long, allow_hyphen_values = true)]
    pub t_end: Option<String>,
    /// Output directory; the study writes into `<OUT>/<study>/`.
    #[arg(long, default_value = "study")]
    pub out: PathBuf,
    /// Members run at the same time (1 or 2).
    #[arg(long, default_value_t = 1)]
    pub jobs: usize,
    /// The model (default: the registry's first, `dissolutive-wetting`).
    #[arg(long)]
    pub model: Option<String>,
    /// No progress bars.
    #[arg(long)]
    pub quiet: bool,
}

/// The marker of a finished member, beside its outputs.
const DONE: &str = "member.json";
/// The configuration a member ran with.
const CONFIG: &str = "config.toml";

/// What one member run did.
#[derive(Clone, Debug, serde::Serialize)]
struct MemberOutcome {
    name: String,
    time: f64,
    steps: u64,
    wall_seconds: f64,
    reused: bool,
    resumed: bool,
}

/// Prepare `dir` for the member of configuration `text`: `Ok(Some(outcome))` if it
/// finished with this configuration, `Ok(None)` to run it (`resume` set when a
/// checkpoint of this configuration is there), an error for another configuration.
fn prepare(dir: &Path, text: &str) -> Result<(Option<MemberOutcome>, bool), CliError> {
    let config = dir.join(CONFIG);
    match std::fs::read_to_string(&config) {
        Ok(had) if had == text => {
            if let Ok(done) = std::fs::read_to_string(dir.join(DONE)) {
                let v: serde_json::Value = serde_json::from_str(&done)
                    .map_err(|e| cli_error!("{}: {e}", dir.join(DONE).display()))?;
                let outcome = MemberOutcome {
                    name: v["name"].as_str().unwrap_or_default().to_string(),
                    time: v["time"].as_f64().unwrap_or(f64::NAN),
                    steps: v["steps"].as_u64().unwrap_or(0),
                    wall_seconds: v["wall_seconds"].as_f64().unwrap_or(f64::NAN),
                    reused: true,
                    resumed: v["resumed"].as_bool().unwrap_or(false),
                };
                return Ok((Some(outcome), false));
            }
            let checkpoint = dir.join(onsager_runtime::driver::CHECKPOINT_NAME);
            Ok((None, checkpoint.exists()))
        }
        Ok(_) => Err(cli_error!(
            "{} holds a run of another configuration (a different study, resolution or end \
             time); give another --out or remove it",
            dir.display()
        )),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
            if dir.exists()
                && std::fs::read_dir(dir)
                    .map_err(|e| cli_error!("{}: {e}", dir.display()))?
                    .next()
                    .is_some()
            {
                return Err(cli_error!(
                    "{} is not empty and holds no study configuration; give another --out",
                    dir.display()
                ));
            }
            std::fs::create_dir_all(dir).map_err(|e| cli_error!("{}: {e}", dir.display()))?;
            onsager_runtime::io::write_atomic(&config, text.as_bytes())
                .map_err(|e| cli_error!("{}: {e}", config.display()))?;
            Ok((None, false))
        }
        Err(e) => Err(cli_error!("{}: {e}", config.display())),
    }
}

/// A member directory held by one study process: `.lock` created exclusively, removed
/// on drop (also when the run fails or is interrupted).
struct MemberLock(PathBuf);

impl MemberLock {
    fn take(dir: &Path) -> Result<Self, CliError> {
        std::fs::create_dir_all(dir).map_err(|e| cli_error!("{}: {e}", dir.display()))?;
        let path = dir.join(".lock");
        match std::fs::OpenOptions::new()
            .write(true)
            .create_new(true)
            .open(&path)
        {
            Ok(_) => Ok(MemberLock(path)),
            Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => Err(cli_error!(
                "{} is in use by another study (the base and flow-near-tj studies share \
                 their member); remove {} if no study is running",
                dir.display(),
                path.display()
            )),
            Err(e) => Err(cli_error!("{}: {e}", path.display())),
        }
    }
}

impl Drop for MemberLock {
    fn drop(&mut self) {
        let _ = std::fs::remove_file(&self.0);
    }
}

/// Run one member (its directory prepared) with `bar` following it.
fn run_member(
    entry: &ModelEntry,
    study: &str,
    member: &Member,
    dir: &Path,
    text: &str,
    bar: &ProgressBar,
) -> Result<MemberOutcome, CliError> {
    let (done, resume) = prepare(dir, text)?;
    let _lock = MemberLock::take(dir)?;
    if let Some(outcome) = done {
        bar.finish_with_message(format!("{}: done earlier", member.name));
        return Ok(outcome);
    }
    let config =
        RunConfig::from_toml_str(text).map_err(|e| cli_error!("member `{}`: {e}", member.name))?;
    let t_end = config.time.t_end;
    let checkpoint = dir.join(onsager_runtime::driver::CHECKPOINT_NAME);
    let start = Instant::now();
    let name = member.name.clone();
    let summary = crate::run::run_entry_stoppable(
        entry,
        &config,
        dir,
        resume.then_some(checkpoint.as_path()),
        |p: &Progress| {
            bar.set_position((p.time / t_end * 1e6).round() as u64);
            bar.set_message(format!("{name}: t = {:.3e} s, step {}", p.time, p.step));
        },
        Some(&STOP),
    )
    .map_err(|e| match e {
        // The run's own message says `--resume`; a study resumes its members itself.
        RunError::Interrupted {
            checkpoint,
            time,
            step,
        } => cli_error!(
            "member `{}` interrupted at t = {time:e} s (step {step}); its state is in the \
             checkpoint {}: run the same `onsager study {study}` command again to resume it \
             (finished members are reused)",
            member.name,
            checkpoint.display()
        ),
        e => cli_error!("member `{}`: {e}", member.name),
    })?;
    let outcome = MemberOutcome {
        name: member.name.clone(),
        time: summary.time,
        steps: summary.steps,
        wall_seconds: start.elapsed().as_secs_f64(),
        reused: false,
        resumed: resume,
    };
    let done = serde_json::to_string_pretty(&json!({
        "name": outcome.name,
        "label": member.label,
        "params": member.params,
        "time": outcome.time,
        "steps": outcome.steps,
        "wall_seconds": outcome.wall_seconds,
        "resumed": outcome.resumed,
    }))
    .map_err(|e| cli_error!("{e}"))?;
    onsager_runtime::io::write_atomic(&dir.join(DONE), done.as_bytes())
        .map_err(|e| cli_error!("{}: {e}", dir.join(DONE).display()))?;
    bar.finish_with_message(format!("{}: finished", member.name));
    Ok(outcome)
}

/// The study's member list: `(member, t_end, frames)`.
type Planned = Vec<(Member, f64, u64)>;

/// Run `onsager study`.
pub fn run(models: &[ModelEntry], args: &StudyArgs) -> Result<String, CliError> {
    if !(1..=2).contains(&args.jobs) {
        return Err(cli_error!(
            "--jobs {}: 1 or 2 members at a time (each run uses every thread already)",
            args.jobs
        ));
    }
    let entry = find_model(models, args.model.as_deref())?;
    let (base_text, source) = match (&args.config, args.resolution) {
        (Some(path), _) => (
            std::fs::read_to_string(path)
                .map_err(|e| cli_error!("cannot read {}: {e}", path.display()))?,
            path.display().to_string(),
        ),
        (None, Resolution::Default) => (
            entry
                .default_config
                .ok_or_else(|| {
                    cli_error!(
                        "model `{}` has no embedded configuration; give one with --config",
                        entry.name
                    )
                })?
                .to_string(),
            "the embedded default configuration".to_string(),
        ),
        (None, Resolution::Paper) => (
            PAPER_CONFIG.to_string(),
            "configs/dissolutive_wetting_paper.toml".to_string(),
        ),
    };
    let base = RunConfig::from_toml_str(&base_text).map_err(|e| cli_error!("{source}: {e}"))?;
    if base.flow.is_none() {
        return Err(cli_error!(
            "{source}: the studies are of the drop with flow; the configuration has no [flow] \
             section"
        ));
    }
    let spec = base.wetting.clone().ok_or_else(|| {
        cli_error!(
            "{source}: no [wetting] section, so no phase is the drop, the substrate or the \
             vapour; the studies need the three phases"
        )
    })?;
    let (report, r0) = interface_report(entry, &base).map_err(|e| cli_error!("{source}: {e}"))?;
    let t_c = report
        .t_c
        .ok_or_else(|| cli_error!("{source}: the interface tool found no σ_LV, so no t_c"))?;
    let sigma_lv = report.sigma["LV"];
    let mut model = (entry.new_2d)();
    base.apply_params::<2, _>(&mut *model)
        .map_err(|e| cli_error!("{source}: {}", e.0.join("; ")))?;
    let swept = SweptParameters::DISSOLUTIVE_WETTING;
    let planned = members(args.study, &swept, &|n| model.param(n))
        .map_err(|e| cli_error!("model `{}`: {e}", entry.name))?;
    let t_end = match &args.t_end {
        Some(t) => EndTime::parse(t).map_err(CliError)?,
        None => EndTime::CapillaryTimes(default_capillary_times(args.study, args.resolution)),
    }
    .seconds(t_c);
    let mut plan: Planned = planned
        .into_iter()
        .map(|m| (m, t_end, frame_count(t_end, t_c)))
        .collect();
    if args.study == StudyKind::Base {
        // Frames every t_c/20 up to t_c: V_n of the phase-change indicator at t/t_c = 1
        // from two states t_c/20 apart.
        plan.push((
            Member {
                name: "early".into(),
                label: "base set to t_c, frames every t_c/20".into(),
                params: Default::default(),
                value: None,
                model_substeps: None,
            },
            t_c.min(t_end),
            20,
        ));
    }
    let root = args.out.join(args.study.name());
    // The flow near the junction is the base set's at its last frame: that study's
    // member is shared (run by whichever study comes first, reused by the other).
    let member_dir = |m: &Member| match args.study {
        StudyKind::FlowNearTj => args.out.join(StudyKind::Base.name()).join(&m.name),
        StudyKind::Base | StudyKind::Diffusivity | StudyKind::Hydrodynamic => root.join(&m.name),
    };
    let texts = plan
        .iter()
        .map(|(m, t, f)| member_config(&base_text, m, *t, *f).map_err(|e| cli_error!("{e}")))
        .collect::<Result<Vec<_>, _>>()?;
    for text in &texts {
        RunConfig::from_toml_str(text).map_err(|e| cli_error!("a member configuration: {e}"))?;
    }
    install_stop_handler();
    let shown = !args.quiet && std::io::stderr().is_terminal();
    let multi = MultiProgress::with_draw_target(if shown {
        ProgressDrawTarget::stderr()
    } else {
        ProgressDrawTarget::hidden()
    });
    let overall = multi.add(ProgressBar::new(plan.len() as u64));
    overall.set_style(
        ProgressStyle::with_template("{prefix} {bar:30} {pos}/{len} members, elapsed {elapsed}")
            .expect("static progress template"),
    );
    overall.set_prefix(format!("study {}", args.study.name()));
    let style = ProgressStyle::with_template("  {bar:30} {percent:>3}% ETA {eta} {msg}")
        .expect("static progress template");
    let bars: Vec<ProgressBar> = plan
        .iter()
        .map(|(m, _, _)| {
            let b = multi.add(ProgressBar::new(1_000_000));
            b.set_style(style.clone());
            b.set_message(format!("{}: waiting", m.name));
            b
        })
        .collect();
    let next = AtomicUsize::new(0);
    let results: Mutex<Vec<Option<Result<MemberOutcome, CliError>>>> =
        Mutex::new(plan.iter().map(|_| None).collect());
    let lines = !args.quiet && !shown;
    std::thread::scope(|scope| {
        for _ in 0..args.jobs.min(plan.len()) {
            scope.spawn(|| loop {
                let i = next.fetch_add(1, Ordering::SeqCst);
                if i >= plan.len() || STOP.load(Ordering::SeqCst) {
                    break;
                }
                let member = &plan[i].0;
                if lines {
                    eprintln!(
                        "study {}: member {} started",
                        args.study.name(),
                        member.name
                    );
                }
                let r = run_member(
                    entry,
                    args.study.name(),
                    member,
                    &member_dir(member),
                    &texts[i],
                    &bars[i],
                );
                if lines {
                    match &r {
                        Ok(o) => eprintln!(
                            "study {}: member {} finished at t = {:.4e} s ({} steps, {:.1} s)",
                            args.study.name(),
                            o.name,
                            o.time,
                            o.steps,
                            o.wall_seconds
                        ),
                        Err(e) => {
                            eprintln!("study {}: member {}: {e}", args.study.name(), member.name)
                        }
                    }
                }
                let failed = r.is_err();
                results.lock().expect("no poisoned results")[i] = Some(r);
                overall.inc(1);
                if failed {
                    // The other members would be of no use without this one's figures.
                    STOP.store(true, Ordering::SeqCst);
                    break;
                }
            });
        }
    });
    overall.finish_and_clear();
    for b in &bars {
        b.finish_and_clear();
    }
    let mut outcomes = Vec::new();
    for (k, r) in results
        .into_inner()
        .expect("no poisoned results")
        .into_iter()
        .enumerate()
    {
        match r {
            Some(Ok(o)) => outcomes.push(o),
            Some(Err(e)) => return Err(e),
            None => {
                return Err(cli_error!(
                    "study {} stopped before member `{}` ran; run the same command again to \
                     continue (finished members are reused, interrupted ones resume)",
                    args.study.name(),
                    plan[k].0.name
                ))
            }
        }
    }
    let scales = WettingScales::estimate(
        &|n| model.param(n),
        &super::interfaces::parameter_map(entry, &[])?,
        &spec,
    )
    .map_err(|e| cli_error!("model `{}`: {e}", entry.name))?;
    let viscosity = |name: &str| {
        model
            .param(name)
            .ok_or_else(|| cli_error!("model `{}` has no parameter `{name}`", entry.name))
    };
    let lambda = viscosity(swept.vapour_viscosity)? / viscosity(swept.liquid_viscosity)?;
    let resolution = match (&args.config, args.resolution) {
        (Some(_), _) => source.clone(),
        (None, Resolution::Default) => "0.5 nm at the interfaces".to_string(),
        (None, Resolution::Paper) => "0.25 nm at the interfaces".to_string(),
    };
    let shortened = if args.t_end.is_none()
        && args.resolution == Resolution::Default
        && default_capillary_times(args.study, args.resolution) < 100.0
    {
        " (shortened from the paper's 100 t_c to finish within an hour)"
    } else {
        ""
    };
    let ctx = Context {
        t_c,
        r0,
        sigma_lv,
        mu_liquid: scales.mu_liquid,
        delta_lv: report
            .delta_estimate
            .get("LV")
            .copied()
            .unwrap_or(scales.delta),
        young: report.angles.young,
        neumann_l: report.angles.neumann_L,
        viscosity_ratio: lambda,
        spec,
        scales,
        geometry: base.domain.geometry,
        note: format!("{resolution}, to t/t_c = {:.3}{shortened}", t_end / t_c),
    };
    let runs: Vec<MemberRun> = plan
        .iter()
        .map(|(m, _, _)| MemberRun {
            member: m.clone(),
            dir: member_dir(m),
        })
        .collect();
    std::fs::create_dir_all(&root).map_err(|e| cli_error!("{}: {e}", root.display()))?;
    let mut comparison = None;
    let figures: Vec<Figure> = match args.study {
        StudyKind::Base => figures::base(&root, &runs[0], runs.get(1), &ctx),
        StudyKind::Diffusivity => figures::diffusivity(&root, &runs, &ctx),
        StudyKind::Hydrodynamic => figures::hydrodynamic(&root, &runs, &ctx),
        StudyKind::FlowNearTj => figures::flow_near_tj(&root, &runs[0], &ctx).map(|(f, c)| {
            comparison = Some(c);
            f
        }),
    }
    .map_err(CliError)?;
    let summary = json!({
        "study": args.study,
        "resolution": resolution,
        "base_configuration": source,
        "t_end": t_end,
        "t_c": t_c,
        "t_end_over_t_c": t_end / t_c,
        "R0": r0,
        "sigma_lv": sigma_lv,
        "sigma": report.sigma,
        "theta_young": report.angles.young,
        "theta_neumann_L": report.angles.neumann_L,
        "delta_lv": ctx.delta_lv,
        "viscosity_ratio": lambda,
        "members": plan.iter().zip(&outcomes).map(|((m, t, f), o)| json!({
            "name": m.name,
            "label": m.label,
            "params": m.params,
            "value": m.value,
            "t_end": t,
            "frames": f,
            "time": o.time,
            "steps": o.steps,
            "wall_seconds": o.wall_seconds,
            "reused": o.reused,
            "resumed": o.resumed,
        })).collect::<Vec<_>>(),
        "figures": figures,
        "flow_comparison": comparison,
    });
    let text = serde_json::to_string_pretty(&summary).map_err(|e| cli_error!("{e}"))?;
    let path = root.join("summary.json");
    onsager_runtime::io::write_atomic(&path, text.as_bytes())
        .map_err(|e| cli_error!("{}: {e}", path.display()))?;
    let mut out = format!(
        "study {}: {} members, {resolution}, t_end = {:.4e} s = {:.3} t_c (t_c = {t_c:.4e} s)\n",
        args.study.name(),
        plan.len(),
        t_end,
        t_end / t_c
    );
    for o in &outcomes {
        let _ = writeln!(
            out,
            "  {}: t = {:.4e} s, {} steps, {:.1} s of wall time{}",
            o.name,
            o.time,
            o.steps,
            o.wall_seconds,
            if o.reused { " (earlier run)" } else { "" }
        );
    }
    for f in &figures {
        let _ = writeln!(out, "  figure {}: {}", f.png.display(), f.caption);
    }
    if let Some(c) = &comparison {
        let _ = writeln!(
            out,
            "  flow near the junction at t = {:.4e} s against Huh–Scriven (θ₁ = {:.2}°, θ₂ = \
             {:.2}°, U_CL = {:.3e} m/s): mean direction cosine {:.3}, median speed ratio {:.3} \
             over {} samples",
            c.time,
            c.theta_1,
            c.theta_2,
            c.contact_line_speed,
            c.mean_direction_cosine,
            c.median_speed_ratio,
            c.samples
        );
    }
    let _ = writeln!(out, "  wrote {}", path.display());
    Ok(out)
}
