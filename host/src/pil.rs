//! Processor-in-the-loop: the firmware's control loop (`firmware-example`'s `control-loop`
//! binary) under QEMU's `mps2-an386` as a [`Controller`] of the host's closed loop, so the same
//! runner, plant, metrics, CSVs and figures serve it as the host's own controllers.
//!
//! Each control period the host sends the measured state as a [`Kind::State`] frame over the
//! board's UART (QEMU's `-serial` on a Unix socket) and waits for the [`Kind::Command`] frame
//! with the torque and the firmware's counts; after the last period it sends [`Kind::End`] and
//! reads the firmware's [`ReportMsg`]. Time on the MCU is QEMU's instruction count
//! (`-icount shift=S`: `2^S` ns per instruction, see [`CpuModel`]); the firmware pauses its
//! clocks while it exchanges frames, so the host's own speed does not enter the MCU's time and
//! the run is deterministic.
//!
//! Link faults ([`LinkFault`]) test both ends' detection: a corrupted or dropped state frame,
//! one out of order, garbage before one, a corrupted reply. A reply that does not arrive in
//! time or fails its checks is a host-side protocol error, and the drives hold the last torque.

use crate::run::Controller;
use crate::scenario::Scenario;
use hmpc_core::link::{
    encode, CommandMsg, CommandSource, Decoder, Kind, LinkError, ReportMsg, Sequence, StateMsg,
    MAX_FRAME, MAX_PAYLOAD,
};
use hmpc_core::safety::SafetyCounters;
use nalgebra::SVector;
use std::io::{Read, Write};
use std::os::unix::net::{UnixListener, UnixStream};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

/// The CPU speed the run models: QEMU's `-icount shift` (`2^shift` ns per instruction).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct CpuModel {
    /// `-icount shift`.
    pub icount_shift: u32,
}

impl CpuModel {
    /// 125 M instructions/s (`shift = 3`): a conservative stand-in for a 168 MHz Cortex-M4F,
    /// which retires fewer than one instruction per cycle on this code.
    pub const DEFAULT: Self = Self { icount_shift: 3 };

    /// Instructions per second.
    pub fn instructions_per_second(self) -> f64 {
        1e9 / f64::from(1u32 << self.icount_shift.min(10))
    }

    /// Instructions in one control period of `dt` seconds.
    pub fn period_budget(self, dt: f64) -> f64 {
        self.instructions_per_second() * dt
    }
}

/// A fault on the link, injected by the host at a control period (`--link-fault KIND@K`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum LinkFault {
    /// One bit of the state frame flipped (the firmware's CRC check must catch it).
    Crc(usize),
    /// The state frame not sent (the firmware's receive times out).
    Drop(usize),
    /// The state frame sent with a sequence number one too far (out of order).
    Sequence(usize),
    /// Garbage bytes before the state frame (skipped and counted; the frame still counts).
    Garbage(usize),
    /// One bit of the firmware's reply flipped on the way (the host's CRC check).
    Reply(usize),
}

impl LinkFault {
    /// Parses `KIND@K` (`crc`, `drop`, `sequence`, `garbage`, `reply`).
    pub fn parse(s: &str) -> Result<Self, String> {
        let (kind, at) = s
            .split_once('@')
            .ok_or_else(|| format!("--link-fault {s}: expected KIND@PERIOD, e.g. crc@10"))?;
        let k: usize = at
            .parse()
            .map_err(|_| format!("--link-fault {s}: period '{at}' is not a number"))?;
        match kind {
            "crc" => Ok(Self::Crc(k)),
            "drop" => Ok(Self::Drop(k)),
            "sequence" => Ok(Self::Sequence(k)),
            "garbage" => Ok(Self::Garbage(k)),
            "reply" => Ok(Self::Reply(k)),
            _ => Err(format!(
                "--link-fault {s}: unknown kind '{kind}' (known: crc, drop, sequence, garbage, reply)"
            )),
        }
    }

    /// The period it happens at.
    pub fn period(self) -> usize {
        match self {
            Self::Crc(k)
            | Self::Drop(k)
            | Self::Sequence(k)
            | Self::Garbage(k)
            | Self::Reply(k) => k,
        }
    }

    /// Whether the firmware (true) or the host detects it.
    pub fn detected_by_firmware(self) -> bool {
        !matches!(self, Self::Reply(_))
    }
}

/// What the firmware reported for one control period.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Period {
    /// Control period.
    pub index: usize,
    /// Where the torque came from.
    pub source: CommandSource,
    /// Instructions of the control task's own work.
    pub control_instructions: u32,
    /// Instructions of the re-plan handed over in this period (0: none).
    pub replan_instructions: u32,
    /// Instructions of the previous period not spent idle.
    pub busy_instructions: u32,
}

/// The firmware under QEMU as a controller of the paper's robot (`NQ` joints, `NA` actuated).
pub struct PilController<const NQ: usize, const NA: usize> {
    qemu: Child,
    stream: UnixStream,
    socket: PathBuf,
    decoder: Decoder,
    received: Sequence,
    sent: u16,
    faults: Vec<LinkFault>,
    last_torque: SVector<f64, NA>,
    timeout: Duration,
    /// The firmware's report per period (replies that did not arrive are missing).
    pub periods: Vec<Period>,
    /// Link errors the host detected (bad or missing replies).
    pub host_protocol_errors: u32,
    /// The firmware's totals (after [`PilController::finish`]).
    pub report: Option<ReportMsg>,
}

/// The QEMU command line of a PIL run.
pub fn qemu_command(qemu: &str, firmware: &Path, socket: &Path, cpu: CpuModel) -> Command {
    let mut cmd = Command::new(qemu);
    cmd.args(["-machine", "mps2-an386", "-cpu", "cortex-m4", "-nographic"])
        .args(["-monitor", "none"])
        .arg("-serial")
        .arg(format!("unix:{}", socket.display()))
        .args(["-semihosting-config", "enable=on,target=native"])
        .arg("-icount")
        .arg(format!("shift={},align=off,sleep=off", cpu.icount_shift))
        .arg("-kernel")
        .arg(firmware);
    cmd
}

impl<const NQ: usize, const NA: usize> PilController<NQ, NA> {
    /// Starts `firmware` under `qemu` and connects to its UART0; `log` takes QEMU's own output
    /// (semihosting and errors).
    pub fn start(
        qemu: &str,
        firmware: &Path,
        cpu: CpuModel,
        faults: Vec<LinkFault>,
        log: &Path,
    ) -> Result<Self, String> {
        if !firmware.is_file() {
            return Err(format!("--firmware {}: no such file", firmware.display()));
        }
        // One socket per controller, also for two in one process.
        static RUNS: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);
        let run = RUNS.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        let socket =
            std::env::temp_dir().join(format!("hmpc-pil-{}-{run}.sock", std::process::id()));
        let _ = std::fs::remove_file(&socket);
        let listener =
            UnixListener::bind(&socket).map_err(|e| format!("{}: {e}", socket.display()))?;
        listener
            .set_nonblocking(true)
            .map_err(|e| format!("{}: {e}", socket.display()))?;
        let log_file = std::fs::File::create(log).map_err(|e| format!("{}: {e}", log.display()))?;
        let err_file = log_file
            .try_clone()
            .map_err(|e| format!("{}: {e}", log.display()))?;
        let mut qemu_child = qemu_command(qemu, firmware, &socket, cpu)
            .stdin(Stdio::null())
            .stdout(log_file)
            .stderr(err_file)
            .spawn()
            .map_err(|e| format!("{qemu}: {e} (install qemu-system-arm)"))?;
        // QEMU connects to the socket as it starts.
        let started = Instant::now();
        let stream = loop {
            match listener.accept() {
                Ok((stream, _)) => break stream,
                Err(e) if e.kind() == std::io::ErrorKind::WouldBlock => {
                    if let Ok(Some(status)) = qemu_child.try_wait() {
                        let _ = std::fs::remove_file(&socket);
                        return Err(format!(
                            "{qemu} exited ({status}) before connecting; see {}",
                            log.display()
                        ));
                    }
                    if started.elapsed() > Duration::from_secs(20) {
                        let _ = qemu_child.kill();
                        let _ = qemu_child.wait();
                        let _ = std::fs::remove_file(&socket);
                        return Err(format!("{qemu} did not connect to {}", socket.display()));
                    }
                    std::thread::sleep(Duration::from_millis(5));
                }
                Err(e) => {
                    let _ = qemu_child.kill();
                    let _ = qemu_child.wait();
                    let _ = std::fs::remove_file(&socket);
                    return Err(format!("{}: {e}", socket.display()));
                }
            }
        };
        // From here on `Drop` stops QEMU and removes the socket on any error.
        let controller = Self {
            qemu: qemu_child,
            stream,
            socket,
            decoder: Decoder::new(),
            received: Sequence::default(),
            sent: 0,
            faults,
            last_torque: SVector::zeros(),
            timeout: Duration::from_secs(60),
            periods: Vec::new(),
            host_protocol_errors: 0,
            report: None,
        };
        controller
            .stream
            .set_nonblocking(false)
            .map_err(|e| format!("{}: {e}", controller.socket.display()))?;
        Ok(controller)
    }

    fn fault_at(&self, period: usize) -> Option<LinkFault> {
        self.faults.iter().copied().find(|f| f.period() == period)
    }

    fn send(&mut self, kind: Kind, payload: &[u8], fault: Option<LinkFault>) -> Result<(), String> {
        let mut frame = [0u8; MAX_FRAME];
        if let Some(LinkFault::Sequence(_)) = fault {
            self.sent = self.sent.wrapping_add(1);
        }
        let n = encode(kind, self.sent, payload, &mut frame).ok_or("frame too long")?;
        self.sent = self.sent.wrapping_add(1);
        let mut bytes = frame[..n].to_vec();
        match fault {
            Some(LinkFault::Crc(_)) => bytes[8] ^= 0x10,
            Some(LinkFault::Drop(_)) => return Ok(()),
            Some(LinkFault::Garbage(_)) => {
                let mut noisy = vec![0x00, 0xA5, 0x13, 0xFF, 0x42, 0x5A, 0x99];
                noisy.extend(bytes);
                bytes = noisy;
            }
            _ => {}
        }
        self.stream
            .write_all(&bytes)
            .map_err(|e| format!("PIL link: {e}"))
    }

    /// The next whole frame from the firmware, or the link error that ended the wait.
    fn receive(&mut self, corrupt: bool) -> Result<(Kind, Vec<u8>), LinkError> {
        let deadline = Instant::now() + self.timeout;
        let mut byte = [0u8; 1];
        let mut count = 0usize;
        loop {
            let left = deadline.saturating_duration_since(Instant::now());
            let read = if left.is_zero() {
                Ok(0)
            } else {
                let _ = self.stream.set_read_timeout(Some(left));
                self.stream.read(&mut byte)
            };
            if !matches!(read, Ok(1)) {
                self.decoder.reset();
                self.received.lost();
                return Err(LinkError::Timeout);
            }
            count += 1;
            if corrupt && count == 10 {
                byte[0] ^= 0x04;
            }
            match self.decoder.push(byte[0]) {
                None => {}
                Some(Err(LinkError::Garbage)) => self.host_protocol_errors += 1,
                Some(Err(e)) => {
                    self.received.lost();
                    return Err(e);
                }
                Some(Ok(frame)) => {
                    if let Err(e) = self.received.accept(frame.seq) {
                        self.received.resync(frame.seq);
                        return Err(e);
                    }
                    return Ok((frame.kind, frame.payload().to_vec()));
                }
            }
        }
    }

    /// One period: send the state (or, for a dropped sample, nothing), read the command.
    fn exchange(&mut self, step: usize, state: Option<&[f64]>) -> Result<SVector<f64, NA>, String> {
        let fault = self.fault_at(step);
        if let Some(x) = state {
            let mut payload = [0u8; MAX_PAYLOAD];
            let n = write_state(step, x, &mut payload).ok_or("state too large for a frame")?;
            self.send(Kind::State, &payload[..n], fault)?;
        }
        let corrupt = matches!(fault, Some(LinkFault::Reply(_)));
        match self.receive(corrupt) {
            Ok((Kind::Command, payload)) => match CommandMsg::<NA>::read(&payload) {
                Ok(msg) if msg.index as usize == step => {
                    self.periods.push(Period {
                        index: step,
                        source: msg.source,
                        control_instructions: msg.control_count,
                        replan_instructions: msg.replan_count,
                        busy_instructions: msg.busy_count,
                    });
                    self.last_torque = SVector::from_fn(|j, _| f64::from(msg.torque[j]));
                    Ok(self.last_torque)
                }
                _ => {
                    self.host_protocol_errors += 1;
                    Ok(self.last_torque)
                }
            },
            Ok(_) | Err(LinkError::Crc | LinkError::Sequence | LinkError::Kind) => {
                self.host_protocol_errors += 1;
                Ok(self.last_torque)
            }
            Err(LinkError::Timeout) => {
                self.host_protocol_errors += 1;
                Err(format!(
                    "PIL: no reply from the firmware at period {step} (QEMU log: see --out or \
                     the log path)"
                ))
            }
            Err(_) => {
                self.host_protocol_errors += 1;
                Ok(self.last_torque)
            }
        }
    }

    /// Ends the run: sends `End`, reads the firmware's report, waits for QEMU to exit.
    pub fn finish(&mut self) -> Result<ReportMsg, String> {
        self.send(Kind::End, &[], None)?;
        let report = match self.receive(false) {
            Ok((Kind::Report, payload)) => ReportMsg::read(&payload)
                .map_err(|e| format!("PIL: bad report from the firmware: {e:?}"))?,
            Ok((kind, _)) => return Err(format!("PIL: expected the report, got {kind:?}")),
            Err(e) => return Err(format!("PIL: no report from the firmware: {e:?}")),
        };
        self.report = Some(report);
        let started = Instant::now();
        loop {
            match self.qemu.try_wait() {
                Ok(Some(status)) if status.success() => break,
                Ok(Some(status)) => return Err(format!("PIL: QEMU exited with {status}")),
                Ok(None) if started.elapsed() > Duration::from_secs(10) => {
                    let _ = self.qemu.kill();
                    return Err("PIL: QEMU did not exit after the report".into());
                }
                Ok(None) => std::thread::sleep(Duration::from_millis(5)),
                Err(e) => return Err(format!("PIL: {e}")),
            }
        }
        Ok(report)
    }
}

/// The state message for `x = [q; q̇]` (f32 on the wire), whatever its length.
fn write_state(step: usize, x: &[f64], out: &mut [u8]) -> Option<usize> {
    macro_rules! sized {
        ($($n:literal),*) => {
            match x.len() {
                $($n => StateMsg::<$n> {
                    index: step as u32,
                    state: core::array::from_fn(|j| x[j] as f32),
                }
                .write(out),)*
                _ => None,
            }
        };
    }
    sized!(2, 4, 6, 8, 10, 12, 14, 16, 18, 20, 22, 24)
}

impl<const NQ: usize, const NA: usize> Drop for PilController<NQ, NA> {
    fn drop(&mut self) {
        if let Ok(None) = self.qemu.try_wait() {
            let _ = self.qemu.kill();
            let _ = self.qemu.wait();
        }
        let _ = std::fs::remove_file(&self.socket);
    }
}

impl<R, const NQ: usize, const NA: usize, const NC: usize, const K: usize>
    Controller<R, NQ, NA, NC, K> for PilController<NQ, NA>
{
    fn name(&self) -> &str {
        "pil"
    }

    fn reset(&mut self, _scenario: &Scenario<R, NQ, NA, NC, K>) -> Result<(), String> {
        Ok(())
    }

    fn command(
        &mut self,
        _scenario: &Scenario<R, NQ, NA, NC, K>,
        step: usize,
        _t: f64,
        q: &SVector<f64, NQ>,
        qd: &SVector<f64, NQ>,
    ) -> Result<SVector<f64, NA>, String> {
        let x: Vec<f64> = q.iter().chain(qd.iter()).copied().collect();
        self.exchange(step, Some(&x))
    }

    fn missing_sample(
        &mut self,
        _scenario: &Scenario<R, NQ, NA, NC, K>,
        step: usize,
        _t: f64,
    ) -> Result<SVector<f64, NA>, String> {
        self.exchange(step, None)
    }

    fn safety(&self) -> SafetyCounters {
        SafetyCounters {
            rejected_samples: self.report.map_or(0, |r| r.rejected_samples),
            ..SafetyCounters::default()
        }
    }
}
