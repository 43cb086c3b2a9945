//! The full geometry property sweep (run by `bench/geometry_sweep.sh`): sweep worlds
//! `first..first + worlds` of `tests/sweep_support`, on `threads` worker threads, with a
//! watchdog that reports any world running past `--hang-seconds` and exits 2 (a hang must not
//! stall the sweep silently). Prints a JSON summary on stdout.
//!
//! `cargo run --release -p templar-nav --example geometry_sweep -- --worlds 100000`

#[path = "../tests/sweep_support/mod.rs"]
mod sweep_support;

use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use sweep_support::{Checks, Totals, run};

struct Args {
    seed: u64,
    first: u64,
    worlds: u64,
    grid_every: u64,
    threads: usize,
    bound_seconds: f64,
    hang_seconds: f64,
    wall_hang_seconds: f64,
}

/// The CPU time (ns) thread `tid` of this process has run, from the scheduler's own account
/// (`/proc/self/task/TID/schedstat`, first field); `None` where /proc does not have it.
fn thread_cpu_ns(tid: u64) -> Option<u64> {
    let text = std::fs::read_to_string(format!("/proc/self/task/{tid}/schedstat")).ok()?;
    text.split_whitespace().next()?.parse().ok()
}

/// The calling thread's id (`/proc/thread-self` links to `PID/task/TID`).
fn current_tid() -> Option<u64> {
    let link = std::fs::read_link("/proc/thread-self").ok()?;
    link.file_name()?.to_str()?.parse().ok()
}

/// What one worker is doing, for the watchdog.
struct Busy {
    /// The world it runs, `u64::MAX` when idle.
    index: AtomicU64,
    /// When that world started: wall ms since the sweep's clock, and the thread's CPU ns.
    wall_ms: AtomicU64,
    cpu_ns: AtomicU64,
    /// The worker's thread id, `u64::MAX` if unknown.
    tid: AtomicU64,
}

impl Default for Busy {
    fn default() -> Self {
        Busy {
            index: AtomicU64::new(u64::MAX),
            wall_ms: AtomicU64::new(0),
            cpu_ns: AtomicU64::new(0),
            tid: AtomicU64::new(u64::MAX),
        }
    }
}

impl Busy {
    /// Called by the worker as it starts world `index` (the index last, so the watchdog never
    /// pairs a new world with the previous one's start).
    fn start(&self, index: u64, wall_ms: u64, cpu_ns: u64) {
        self.wall_ms.store(wall_ms, Ordering::Relaxed);
        self.cpu_ns.store(cpu_ns, Ordering::Relaxed);
        self.index.store(index, Ordering::Release);
    }

    /// The world running at wall time `now_ms`, with the CPU time (if known) and the wall time
    /// spent on it so far.
    fn running(&self, now_ms: u64) -> Option<(u64, Option<u64>, u64)> {
        let index = self.index.load(Ordering::Acquire);
        if index == u64::MAX {
            return None;
        }
        let tid = self.tid.load(Ordering::Relaxed);
        let cpu = (tid != u64::MAX)
            .then(|| thread_cpu_ns(tid))
            .flatten()
            .map(|now| now.saturating_sub(self.cpu_ns.load(Ordering::Relaxed)));
        let wall = now_ms.saturating_sub(self.wall_ms.load(Ordering::Relaxed));
        Some((index, cpu, wall))
    }
}

fn parse() -> Result<Args, String> {
    let mut args = Args {
        seed: 2012,
        first: 0,
        worlds: 100_000,
        grid_every: 20,
        threads: 1,
        bound_seconds: 1.0,
        hang_seconds: 60.0,
        wall_hang_seconds: 3600.0,
    };
    let mut it = std::env::args().skip(1);
    while let Some(flag) = it.next() {
        let value = it.next().ok_or(format!("{flag} needs a value"))?;
        let bad = |e: &dyn std::fmt::Display| format!("{flag} {value}: {e}");
        match flag.as_str() {
            "--seed" => args.seed = value.parse().map_err(|e| bad(&e))?,
            "--first" => args.first = value.parse().map_err(|e| bad(&e))?,
            "--worlds" => args.worlds = value.parse().map_err(|e| bad(&e))?,
            "--grid-every" => args.grid_every = value.parse().map_err(|e| bad(&e))?,
            "--threads" => args.threads = value.parse().map_err(|e| bad(&e))?,
            "--bound-seconds" => args.bound_seconds = value.parse().map_err(|e| bad(&e))?,
            "--hang-seconds" => args.hang_seconds = value.parse().map_err(|e| bad(&e))?,
            "--wall-hang-seconds" => args.wall_hang_seconds = value.parse().map_err(|e| bad(&e))?,
            _ => return Err(format!("unknown flag {flag}")),
        }
    }
    if args.threads == 0 || args.threads > 64 || args.grid_every == 0 {
        return Err("--threads must be 1..=64 and --grid-every >= 1".into());
    }
    Ok(args)
}

fn main() {
    let args = match parse() {
        Ok(args) => args,
        Err(e) => {
            eprintln!("geometry_sweep: {e}");
            std::process::exit(2);
        }
    };
    let clock = Instant::now();
    let totals = Arc::new(Mutex::new(Totals::default()));
    let next = Arc::new(AtomicU64::new(args.first));
    let end = args.first + args.worlds;
    let busy: Arc<Vec<Busy>> = Arc::new((0..args.threads).map(|_| Busy::default()).collect());
    let workers: Vec<_> = (0..args.threads)
        .map(|w| {
            let (totals, next, busy) = (totals.clone(), next.clone(), busy.clone());
            let (seed, grid_every, bound) = (args.seed, args.grid_every, args.bound_seconds);
            // One line per world on stderr, for profiling.
            let verbose = std::env::var_os("SWEEP_VERBOSE").is_some();
            std::thread::spawn(move || {
                let tid = current_tid();
                busy[w]
                    .tid
                    .store(tid.unwrap_or(u64::MAX), Ordering::Relaxed);
                loop {
                    let index = next.fetch_add(1, Ordering::Relaxed);
                    if index >= end {
                        break;
                    }
                    let cpu = tid.and_then(thread_cpu_ns).unwrap_or(0);
                    busy[w].start(index, clock.elapsed().as_millis() as u64, cpu);
                    let checks = if index % grid_every == 0 {
                        Checks::Grid
                    } else {
                        Checks::Generated
                    };
                    let outcome = run(seed, index, checks);
                    if verbose {
                        eprintln!(
                            "{index} {:.3} s, stages {:?}, {:?}",
                            outcome.seconds, outcome.stages, outcome.rejections
                        );
                    }
                    busy[w].index.store(u64::MAX, Ordering::Relaxed);
                    totals
                        .lock()
                        .expect("no worker panics")
                        .add(index, &outcome, bound);
                }
            })
        })
        .collect();
    let hang_ns = (args.hang_seconds * 1e9) as u64;
    let wall_hang_ms = (args.wall_hang_seconds * 1000.0) as u64;
    while workers.iter().any(|w| !w.is_finished()) {
        std::thread::sleep(Duration::from_millis(200));
        let now = clock.elapsed().as_millis() as u64;
        for worker in busy.iter() {
            let Some((index, cpu_ns, wall_ms)) = worker.running(now) else {
                continue;
            };
            // Without a per-thread CPU clock, wall time is all there is.
            let hung = match cpu_ns {
                Some(cpu_ns) => cpu_ns > hang_ns || wall_ms > wall_hang_ms,
                None => wall_ms > hang_ns / 1_000_000,
            };
            if hung {
                let (_, _, seed) = sweep_support::draw_spec(args.seed, index);
                eprintln!(
                    "geometry_sweep: world {index} (seed {seed}) still running after {:.1} s of \
                     CPU time ({:.1} s wall; budgets {} s CPU, {} s wall): HANG",
                    cpu_ns.unwrap_or(0) as f64 / 1e9,
                    wall_ms as f64 / 1000.0,
                    args.hang_seconds,
                    args.wall_hang_seconds,
                );
                std::process::exit(2);
            }
        }
    }
    for w in workers {
        if w.join().is_err() {
            eprintln!("geometry_sweep: a worker panicked (see above): FAIL");
            std::process::exit(1);
        }
    }
    let totals = totals.lock().expect("workers are done");
    let summary = serde_json::json!({
        "seed": args.seed,
        "first": args.first,
        "worlds": totals.worlds,
        "threads": args.threads,
        "seconds": clock.elapsed().as_secs_f64(),
        "generated": totals.generated,
        "refused_by_draw_budget": totals.refused,
        "raw_planned": totals.raw_planned,
        "raw_connected": totals.raw_connected,
        "grid_every": args.grid_every,
        "grid_checked": totals.grid_checked,
        "grid_within_bound": totals.grid_within,
        "grid_disconnected": totals.grid_disconnected,
        "bound_seconds": args.bound_seconds,
        "max_world_seconds": totals.max_seconds,
        "stage_seconds_generation_guidance_grid_raw": totals.stage_seconds,
        "slow_worlds": totals.slow.iter().map(|(i, s, t)| serde_json::json!([i, s, t])).collect::<Vec<_>>(),
        "failures": totals.failures.iter().map(|(i, s, f)| serde_json::json!([i, s, f])).collect::<Vec<_>>(),
    });
    println!("{summary:#}");
    if !totals.failures.is_empty() {
        std::process::exit(1);
    }
}
