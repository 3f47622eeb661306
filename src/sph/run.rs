//! The one run loop of every command (`eval`, `run`, the studies and the search): steps a
//! [`Simulation`] to its end time, landing exactly on it, calls the caller's observer on the
//! sampling schedule, says which samples carry a frame, and reports progress. What is measured
//! or written at a sample is the caller's (gauges, probes, frames): nothing a caller does not
//! ask for is computed.

use crate::sph::solver::{Instability, Simulation};
use indicatif::{ProgressBar, ProgressStyle};
use std::io::IsTerminal;
use std::time::Instant;

/// How to report progress.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Progress {
    /// no output
    Quiet,
    /// an indicatif bar with ETA on a terminal, a plain line every 10 % otherwise
    Auto,
}

/// When the observer is called.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Sampling {
    /// after every step (not at the start: the caller sees the initial state before the loop)
    EveryStep,
    /// at t = 0 (sample 0), then at the first step reaching n x interval (s), and at the end time
    Interval(f64),
}

/// What a caller asks of the loop.
#[derive(Clone, Debug)]
pub struct RunControl<'a> {
    /// name shown in progress lines
    pub label: &'a str,
    /// simulated end time (s); the last step is shortened to land on it
    pub end_time: f64,
    /// when the observer runs
    pub sampling: Sampling,
    /// a frame every this many samples, counting sample 0 (`Some(0)`: sample 0 only; None: no
    /// frames)
    pub frame_every: Option<usize>,
    /// with `Sampling::Interval`: a second schedule (s) for sensors read at their own rate: the
    /// observer is also called at t = 0 and at the first step reaching each multiple of it,
    /// with `SampleInfo::row` false where no row is due (None: rows only)
    pub sensor_interval: Option<f64>,
    /// progress reporting
    pub progress: Progress,
}

/// What the observer is told about a sample.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct SampleInfo {
    /// 0 for the first sample
    pub index: usize,
    /// whether the caller should write a frame at this sample
    pub frame: bool,
    /// whether a row of the sampling schedule is due (always, without a sensor schedule)
    pub row: bool,
    /// whether a sensor reading is due (see `RunControl::sensor_interval`)
    pub sensor: bool,
}

impl RunControl<'_> {
    fn frame_at(&self, index: usize) -> bool {
        match self.frame_every {
            None => false,
            Some(0) => index == 0,
            Some(n) => index.is_multiple_of(n),
        }
    }
}

/// Progress output: a bar on a terminal, plain lines every 10 % otherwise.
struct Reporter {
    bar: Option<ProgressBar>,
    plain: bool,
    next_line: f64,
    started: Instant,
}

impl Reporter {
    fn new(progress: Progress) -> Reporter {
        let auto = progress == Progress::Auto;
        let bar = (auto && std::io::stderr().is_terminal()).then(|| {
            let b = ProgressBar::new(1000);
            b.set_style(
                ProgressStyle::with_template(
                    "{elapsed_precise} [{bar:40}] {percent:>3}% ETA {eta} {msg}",
                )
                .unwrap_or_else(|_| ProgressStyle::default_bar()),
            );
            b
        });
        Reporter {
            plain: auto && bar.is_none(),
            bar,
            next_line: 0.1,
            started: Instant::now(),
        }
    }

    fn update<const D: usize>(&mut self, sim: &Simulation<D>, ctl: &RunControl) {
        let frac = sim.time / ctl.end_time;
        if let Some(b) = &self.bar {
            b.set_position((frac * 1000.0) as u64);
            if sim.steps.is_multiple_of(50) {
                let rate = sim.steps as f64 / self.started.elapsed().as_secs_f64().max(1e-9);
                b.set_message(format!(
                    "t={:.3} s, {} steps, {:.0} steps/s",
                    sim.time, sim.steps, rate
                ));
            }
        } else if self.plain && frac >= self.next_line {
            let el = self.started.elapsed().as_secs_f64();
            eprintln!(
                "{}: t={:.3}/{} s ({:.0} %), {} steps, {:.0} s elapsed, ETA {:.0} s",
                ctl.label,
                sim.time,
                ctl.end_time,
                100.0 * frac,
                sim.steps,
                el,
                el * (1.0 - frac) / frac.max(1e-9)
            );
            self.next_line += 0.1;
        }
    }

    fn finish(&self) {
        if let Some(b) = &self.bar {
            b.finish_and_clear();
        }
    }
}

/// Run `sim` to `ctl.end_time`, calling `observe` on the sampling schedule. Returns the
/// instability that stopped the run early (None when it reached the end time), or the first
/// error of the observer (writing a frame, say), which stops the run at once.
pub fn run<const D: usize, E>(
    sim: &mut Simulation<D>,
    ctl: &RunControl,
    mut observe: impl FnMut(&Simulation<D>, SampleInfo) -> Result<(), E>,
) -> Result<Option<Instability>, E> {
    let mut reporter = Reporter::new(ctl.progress);
    let mut index = 0usize;
    let mut sensor_index = 0usize;
    let mut sample = |sim: &Simulation<D>, index: &mut usize, row: bool, sensor: bool| {
        let info = SampleInfo {
            index: *index,
            frame: row && ctl.frame_at(*index),
            row,
            sensor,
        };
        if row {
            *index += 1;
        }
        observe(sim, info)
    };
    if let Sampling::Interval(_) = ctl.sampling {
        sensor_index += ctl.sensor_interval.is_some() as usize;
        sample(sim, &mut index, true, ctl.sensor_interval.is_some())?;
    }
    let end = ctl.end_time;
    let mut failure = None;
    while sim.time < end - 1e-12 {
        // land exactly on the end time
        if sim.time + sim.dt > end {
            sim.dt = (end - sim.time).max(1e-15);
        }
        if let Err(e) = sim.step() {
            failure = Some(e);
            break;
        }
        let at_end = sim.time >= end - 1e-12;
        let due = |k: usize, dt: f64| sim.time >= k as f64 * dt - 1e-12 || at_end;
        let row = match ctl.sampling {
            Sampling::EveryStep => true,
            Sampling::Interval(dt) => due(index, dt),
        };
        let sensor = match ctl.sensor_interval {
            Some(dt) if due(sensor_index, dt) => {
                // one reading per multiple reached (a step longer than the interval skips some)
                sensor_index = ((sim.time + 1e-12) / dt).floor() as usize + 1;
                true
            }
            _ => false,
        };
        if row || sensor {
            if let Err(e) = sample(sim, &mut index, row, sensor) {
                reporter.finish();
                return Err(e);
            }
        }
        reporter.update(sim, ctl);
    }
    reporter.finish();
    Ok(failure)
}

/// Run to `t_end` quietly, calling `observe` after every step; stops at the first instability.
pub fn run_until<const D: usize>(
    sim: &mut Simulation<D>,
    t_end: f64,
    mut observe: impl FnMut(&Simulation<D>),
) -> Result<(), Instability> {
    let ctl = RunControl {
        label: "",
        end_time: t_end,
        sampling: Sampling::EveryStep,
        frame_every: None,
        sensor_interval: None,
        progress: Progress::Quiet,
    };
    let r: Result<_, std::convert::Infallible> = run(sim, &ctl, |s, _| {
        observe(s);
        Ok(())
    });
    match r {
        Ok(None) => Ok(()),
        Ok(Some(inst)) => Err(inst),
        Err(never) => match never {},
    }
}
