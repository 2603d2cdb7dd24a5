//! `hmpc pil`: the firmware's control loop closed over the paper's plant, processor in the
//! loop under QEMU (`hmpc::pil`), next to the host's f64 MPC on the same schedule.
//!
//! `hmpc pil --firmware ELF [--scenario paper|FILE] [--set KEY=VALUE]… [--icount-shift S]
//! [--link-fault KIND@K]… [--out DIR] [--json] [--quiet] [--qemu PATH]` runs the scenario with
//! the firmware as the controller, then the host's MPC with `mpc.schedule = real-time` (what
//! the firmware runs) and the instant one, and prints the PIL table (or one JSON object). With
//! `--out` it writes `pil.csv` and `host.csv` (the columns of `hmpc simulate`), the overlaid
//! figures, `periods.csv` (the firmware's counts per period) and `pil.json`.
//!
//! Exit status: 0 when the loop held (no deadline miss, no fallback, every protocol error one
//! of the injected link faults, each detected by the side it should be), 1 otherwise, 2 for a
//! bad argument or scenario.

use crate::cli::runner::{check_out_dir, run_with_progress, write_outputs};
use crate::metrics::Metrics;
use crate::mpc_run::{median, PaperMpcController, Schedule};
use crate::pil::{CpuModel, LinkFault, Period, PilController};
use crate::run::Run;
use crate::scenario::{set, PaperScenario};
use hmpc_core::link::ReportMsg;
use hmpc_core::models::ScorpioReduced;
use serde_json::{json, Value};
use std::path::PathBuf;
use std::process::ExitCode;

/// Arguments of `hmpc pil`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// The firmware ELF (`firmware-example`'s `control-loop` binary, QEMU build).
    #[arg(long)]
    pub firmware: PathBuf,
    /// Scenario: `paper`, or a scenario file of robot `scorpio-reduced` (the plant side: its
    /// duration, faults and noise; the firmware's controller is the paper's).
    #[arg(long, default_value = "paper")]
    pub scenario: String,
    /// Override a key of the scenario file (repeatable).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub set: Vec<String>,
    /// The modelled CPU speed: QEMU `-icount shift` (2^S ns per instruction; 3 = 125 M
    /// instructions/s, the fastest allowed).
    #[arg(long, default_value_t = CpuModel::DEFAULT.icount_shift)]
    pub icount_shift: u32,
    /// Inject a link fault at a control period: `crc@K`, `drop@K`, `sequence@K`,
    /// `garbage@K`, `reply@K` (repeatable).
    #[arg(long = "link-fault", value_name = "KIND@K")]
    pub link_faults: Vec<String>,
    /// Directory for the CSVs, figures and `pil.json`.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Print one JSON object instead of the table.
    #[arg(long)]
    pub json: bool,
    /// No progress line.
    #[arg(long)]
    pub quiet: bool,
    /// The QEMU binary.
    #[arg(long, default_value = "qemu-system-arm")]
    pub qemu: String,
}

/// What `hmpc pil` measured.
struct Outcome {
    pil: Run,
    host: Run,
    instant: Run,
    periods: Vec<Period>,
    report: ReportMsg,
    host_protocol_errors: u32,
    faults: Vec<LinkFault>,
    cpu: CpuModel,
    dt: f64,
    replan_period: usize,
}

enum Failure {
    Usage(String),
    Run(String),
}

fn scenario(args: &Args) -> Result<PaperScenario, Failure> {
    if args.scenario == "paper" {
        if !args.set.is_empty() {
            return Err(Failure::Usage(
                "--set changes a scenario file: use --scenario scenarios/paper.toml".into(),
            ));
        }
        return Ok(PaperScenario::paper());
    }
    let file =
        set::load_file(std::path::Path::new(&args.scenario), &args.set).map_err(Failure::Usage)?;
    if file.robot != "scorpio-reduced" {
        return Err(Failure::Usage(format!(
            "--scenario {}: robot = \"{}\"; the firmware's controller is the paper's \
             (scorpio-reduced)",
            args.scenario, file.robot
        )));
    }
    let scenario = file
        .build::<ScorpioReduced, 8, 4, 4, 2>()
        .map_err(Failure::Usage)?;
    // The firmware's controller is compiled in: a file may change the plant side only.
    let paper = PaperScenario::paper();
    if scenario.steps > paper.steps {
        return Err(Failure::Usage(format!(
            "--scenario {}: {} control periods; the firmware's nominal table covers the paper's {}",
            args.scenario, scenario.steps, paper.steps
        )));
    }
    if scenario.mpc != paper.mpc || scenario.tasks != paper.tasks || scenario.dt != paper.dt {
        return Err(Failure::Usage(format!(
            "--scenario {}: its tasks, control period or [mpc]/[limits]/[safety] settings differ \
             from the paper's, which the firmware's controller is built with (a PIL scenario \
             may change the plant, the faults and the noise, and shorten the run)",
            args.scenario
        )));
    }
    Ok(scenario)
}

fn execute(args: &Args) -> Result<Outcome, Failure> {
    if args.icount_shift < 3 {
        return Err(Failure::Usage(format!(
            "--icount-shift {}: below 3 models a CPU faster than 125 M instructions/s",
            args.icount_shift
        )));
    }
    if args.icount_shift > 7 {
        return Err(Failure::Usage(format!(
            "--icount-shift {}: above 7 (under 7.8 M instructions/s) the firmware's idle \
             measurement no longer resolves a period",
            args.icount_shift
        )));
    }
    if !args.firmware.is_file() {
        return Err(Failure::Usage(format!(
            "--firmware {}: no such file (build it: scripts/pil-report.sh, or see \
             firmware-example/README.md)",
            args.firmware.display()
        )));
    }
    let faults = args
        .link_faults
        .iter()
        .map(|s| LinkFault::parse(s))
        .collect::<Result<Vec<_>, _>>()
        .map_err(Failure::Usage)?;
    let mut scenario = scenario(args)?;
    if let Some(dir) = &args.out {
        check_out_dir(dir).map_err(Failure::Usage)?;
    }
    if let Some(f) = faults.iter().find(|f| f.period() >= scenario.steps) {
        return Err(Failure::Usage(format!(
            "--link-fault at period {}: the run has {} periods",
            f.period(),
            scenario.steps
        )));
    }
    // Period 0's state is the set-up's (the first plan is made from it before the loop).
    if faults.iter().any(|f| f.period() == 0) {
        return Err(Failure::Usage(
            "--link-fault at period 0: the first state starts the loop; fault a later period"
                .into(),
        ));
    }
    let mut periods: Vec<usize> = faults.iter().map(|f| f.period()).collect();
    periods.sort_unstable();
    if let Some(w) = periods.windows(2).find(|w| w[0] == w[1]) {
        return Err(Failure::Usage(format!(
            "--link-fault: two faults at period {}; one per period",
            w[0]
        )));
    }
    let cpu = CpuModel {
        icount_shift: args.icount_shift,
    };
    let log = match &args.out {
        Some(dir) => dir.join("qemu.log"),
        None => std::env::temp_dir().join(format!("hmpc-pil-{}.log", std::process::id())),
    };
    let mut pil =
        PilController::<8, 4>::start(&args.qemu, &args.firmware, cpu, faults.clone(), &log)
            .map_err(Failure::Run)?;
    let mut pil_run = run_with_progress(&scenario, &mut pil, args.quiet).map_err(Failure::Run)?;
    let report = pil.finish().map_err(Failure::Run)?;
    pil_run.rejected_samples = report.rejected_samples;

    // The host's f64 MPC on the firmware's schedule, then the paper's instant one.
    scenario.schedule = Schedule::RealTime;
    let host_mpc = |schedule| {
        PaperMpcController::paper(scenario.mpc, false, None).map(|c| c.with_schedule(schedule))
    };
    let mut host = host_mpc(Schedule::RealTime).map_err(Failure::Run)?;
    let mut host_run = run_with_progress(&scenario, &mut host, true).map_err(Failure::Run)?;
    // `host.csv` beside `pil.csv`, "host" beside "pil" in the figures.
    host_run.controller = "host".into();
    let mut instant = host_mpc(Schedule::Instant).map_err(Failure::Run)?;
    let instant_run = run_with_progress(&scenario, &mut instant, true).map_err(Failure::Run)?;
    Ok(Outcome {
        pil: pil_run,
        host: host_run,
        instant: instant_run,
        periods: pil.periods.clone(),
        report,
        host_protocol_errors: pil.host_protocol_errors,
        faults,
        cpu,
        dt: scenario.dt,
        replan_period: scenario.mpc.execution_steps,
    })
}

fn max_u32(v: impl Iterator<Item = u32>) -> u32 {
    v.max().unwrap_or(0)
}

impl Outcome {
    fn expected_errors(&self) -> (u32, u32) {
        let fw = self
            .faults
            .iter()
            .filter(|f| f.detected_by_firmware())
            .count() as u32;
        (fw, self.faults.len() as u32 - fw)
    }

    /// Whether the loop held (see the module documentation).
    fn passed(&self) -> bool {
        let (fw, host) = self.expected_errors();
        self.report.deadline_misses == 0
            && self.report.fallback_steps == 0
            && self.report.protocol_errors == fw
            && self.host_protocol_errors == host
            && self.report.control_periods as usize == self.pil.steps
    }

    fn to_json(&self) -> Value {
        let pil = Metrics::of(&self.pil);
        let host = Metrics::of(&self.host);
        let instant = Metrics::of(&self.instant);
        let budget = self.cpu.period_budget(self.dt);
        let replans: Vec<f64> = self
            .periods
            .iter()
            .filter(|p| p.replan_instructions > 0)
            .map(|p| f64::from(p.replan_instructions))
            .collect();
        let max_replan = replans.iter().copied().fold(0.0, f64::max);
        let max_control = max_u32(self.periods.iter().map(|p| p.control_instructions));
        let max_busy = max_u32(self.periods.iter().map(|p| p.busy_instructions));
        let (fw_expected, host_expected) = self.expected_errors();
        let relative = (pil.accumulated_error_norm - host.accumulated_error_norm)
            / host.accumulated_error_norm;
        json!({
            "scenario": self.pil.scenario,
            "passed": self.passed(),
            "cpu_model": {
                "instructions_per_second": self.cpu.instructions_per_second(),
                "icount_shift": self.cpu.icount_shift,
                "period_budget_instructions": budget,
                "stands_in_for": "a 168 MHz Cortex-M4F (QEMU mps2-an386)",
            },
            "accumulated_error_norm": pil.accumulated_error_norm,
            "host_accumulated_error_norm": host.accumulated_error_norm,
            "relative_difference_to_host": relative,
            "host_instant_accumulated_error_norm": instant.accumulated_error_norm,
            "accumulated_error_norm_by_task": pil.accumulated_error_norm_by_task,
            "host_accumulated_error_norm_by_task": host.accumulated_error_norm_by_task,
            "max_abs_error": pil.max_abs_error,
            "host_max_abs_error": host.max_abs_error,
            "task_names": pil.task_names,
            "hierarchy_held_fraction": pil.hierarchy_held_fraction,
            "host_hierarchy_held_fraction": host.hierarchy_held_fraction,
            "control_periods": self.report.control_periods,
            "deadline_misses": self.report.deadline_misses,
            "fallback_steps": self.report.fallback_steps,
            "plans_failed": self.report.plans_failed,
            "rejected_samples": self.report.rejected_samples,
            "protocol_errors": self.report.protocol_errors + self.host_protocol_errors,
            "firmware_protocol_errors": self.report.protocol_errors,
            "host_protocol_errors": self.host_protocol_errors,
            "link_faults_injected": self.faults.len(),
            "expected_protocol_errors": {"firmware": fw_expected, "host": host_expected},
            "max_period_instructions": max_busy,
            "max_period_share": f64::from(max_busy) / budget,
            "max_control_task_instructions": max_control,
            "max_control_task_share": f64::from(max_control) / budget,
            "replan_instructions": {
                "count": replans.len(),
                "median": median(&replans),
                "max": max_replan,
                "first_plan_before_the_loop": self.report.first_plan_count,
                "prepare_before_the_first_sample": self.report.prepare_count,
                "max_share_of_window": max_replan / (budget * self.replan_period as f64),
            },
            "replan_window_periods": self.replan_period,
            "max_abs_torque": pil.max_abs_torque,
        })
    }

    fn table(&self) -> String {
        let j = self.to_json();
        let pil = Metrics::of(&self.pil);
        let host = Metrics::of(&self.host);
        let mut s = String::new();
        s.push_str(&format!(
            "PIL ({}, {:.0} M instructions/s, budget {:.0} per period) vs host f64 (real-time schedule)\n",
            self.pil.scenario,
            self.cpu.instructions_per_second() / 1e6,
            self.cpu.period_budget(self.dt)
        ));
        s.push_str(&format!(
            "  accumulated error norm   {:.6}  host {:.6}  ({:+.3} %; host instant {:.6})\n",
            pil.accumulated_error_norm,
            host.accumulated_error_norm,
            100.0 * j["relative_difference_to_host"].as_f64().unwrap_or(0.0),
            Metrics::of(&self.instant).accumulated_error_norm
        ));
        for (k, name) in pil.task_names.iter().enumerate() {
            s.push_str(&format!(
                "  max |error| {name:<12} {:?}  host {:?}\n",
                pil.max_abs_error[k]
                    .iter()
                    .map(|v| (v * 1e6).round() / 1e6)
                    .collect::<Vec<_>>(),
                host.max_abs_error[k]
                    .iter()
                    .map(|v| (v * 1e6).round() / 1e6)
                    .collect::<Vec<_>>()
            ));
        }
        s.push_str(&format!(
            "  hierarchy held {:.3} (host {:.3})\n  periods {}, deadline misses {}, fallback steps {}, protocol errors {} (firmware {}, host {}; {} link faults injected)\n",
            pil.hierarchy_held_fraction,
            host.hierarchy_held_fraction,
            self.report.control_periods,
            self.report.deadline_misses,
            self.report.fallback_steps,
            self.report.protocol_errors + self.host_protocol_errors,
            self.report.protocol_errors,
            self.host_protocol_errors,
            self.faults.len()
        ));
        s.push_str(&format!(
            "  re-plan instructions median {} max {} (first plan, before the loop: {}, after a preparation of {}), max period busy {} ({:.1} %), max control task {} ({:.1} %)\n",
            j["replan_instructions"]["median"],
            j["replan_instructions"]["max"],
            self.report.first_plan_count,
            self.report.prepare_count,
            j["max_period_instructions"],
            100.0 * j["max_period_share"].as_f64().unwrap_or(0.0),
            j["max_control_task_instructions"],
            100.0 * j["max_control_task_share"].as_f64().unwrap_or(0.0),
        ));
        s.push_str(if self.passed() {
            "  result: pass\n"
        } else {
            "  result: FAIL\n"
        });
        s
    }

    fn periods_csv(&self) -> String {
        let mut s = String::from(
            "period,source,control_instructions,replan_instructions,busy_instructions\n",
        );
        for p in &self.periods {
            s.push_str(&format!(
                "{},{},{},{},{}\n",
                p.index,
                p.source.name(),
                p.control_instructions,
                p.replan_instructions,
                p.busy_instructions
            ));
        }
        s
    }
}

fn output(args: &Args, outcome: &Outcome) -> Result<(), String> {
    if args.json {
        crate::outln!("{}", outcome.to_json())?;
    } else {
        crate::out!("{}", outcome.table())?;
    }
    if let Some(dir) = &args.out {
        write_outputs(&[&outcome.host, &outcome.pil], dir, args.json)?;
        let periods = dir.join("periods.csv");
        std::fs::write(&periods, outcome.periods_csv())
            .map_err(|e| format!("{}: {e}", periods.display()))?;
        let json_path = dir.join("pil.json");
        let text = serde_json::to_string_pretty(&outcome.to_json()).map_err(|e| e.to_string())?;
        std::fs::write(&json_path, text + "\n")
            .map_err(|e| format!("{}: {e}", json_path.display()))?;
        if !args.json {
            crate::outln!("wrote {}\nwrote {}", periods.display(), json_path.display())?;
        }
    }
    Ok(())
}

/// Runs `hmpc pil`.
pub fn run(args: Args) -> ExitCode {
    match execute(&args) {
        Ok(outcome) => {
            if let Err(e) = output(&args, &outcome) {
                eprintln!("hmpc pil: {e}");
                return ExitCode::FAILURE;
            }
            if outcome.passed() {
                ExitCode::SUCCESS
            } else {
                eprintln!("hmpc pil: the loop did not hold (deadline misses, fallbacks or unexpected protocol errors)");
                ExitCode::FAILURE
            }
        }
        Err(Failure::Usage(e)) => {
            eprintln!("hmpc pil: {e}");
            ExitCode::from(2)
        }
        Err(Failure::Run(e)) => {
            eprintln!("hmpc pil: {e}");
            ExitCode::FAILURE
        }
    }
}
