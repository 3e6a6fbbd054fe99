//! The simulated scaling study of `plahx bench cluster`: how an island-model job would run on 8,
//! 64 or 512 workers when only 2 cores are here, fed with the local measurements in [`Measured`]
//! (island generation times, message sizes, the coordinator's CPU costs, a one-way latency
//! `latency_seconds + bytes · seconds_per_byte`). Island times are bootstrapped with a seeded
//! ChaCha8 RNG: a measured generation row uniformly, then an island of it uniformly.
//!
//! **Star** (today's lockstep design): per generation the coordinator sends the W Steps one after
//! another; a worker starts when its Step arrives and list-schedules its I islands (indivisible
//! tasks) on T threads, each to the earliest-free thread, then sends one StepDone. The coordinator
//! is one server: after its last send (a send loop does not interleave receives) it handles the
//! StepDones in arrival order, then runs the driver step for all K = W·I islands, then sends the
//! next generation.
//!
//! **Ring** (worker-to-worker migration): worker w starts generation g+1 once it has finished g
//! and its predecessor's migrants of g have arrived (a lone worker feeds itself, locally). Each
//! worker also sends the coordinator a summary (bound, plans), taken as a quarter of a StepDone
//! in bytes and in handling cost, through the same single-server queue. The coordinator gates
//! no one; its lag shows only in `bound_lag_seconds`. The driver's routing moves to the workers
//! and its archive merge is taken as part of handling a summary.
//!
//! Method: instead of an event heap, the equivalent direct computation in O(events · log events).
//! In the star each generation's events depend only on the time it starts, and a FIFO server over
//! sorted arrivals (`free = max(free, arrival) + service`) is what an event queue would do. In the
//! ring a worker's start is the max of its two conditions, generation by generation; since the
//! coordinator gates no one, its queue runs afterwards over all summaries, sorted by (arrival,
//! generation, worker) as the deterministic tie-break. [`WARMUP_GENERATIONS`] run unmeasured
//! first; the measured window runs, in the star, from the first measured generation's first send
//! to the last one's driver end and, in the ring, from all workers having ended the warm-up to all
//! having ended the last generation. A worker is busy from its first island's start to its last
//! island's end in a generation, idle otherwise. W, I, T and generations are clamped to ≥ 1.
//!
//! Left out: contention on the coordinator's NIC and the fabric (a latency does not depend on
//! other messages in flight, so a saturated link looks faster than it is); stragglers beyond the
//! measured samples (other tenants, OS jitter; Rust has no GC pauses) and correlation between an
//! island's generations (each draw is independent); failures, restarts and leases; the ring's
//! bound broadcasts (rare after the first improvements) and the cost of pruning with a stale
//! bound; and migration's effect on search: only time is simulated, not how many generations
//! each topology needs for the same plan quality.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::Serialize;
use std::cmp::{Ordering, Reverse};
use std::collections::BinaryHeap;

/// Generations simulated before measuring, so the ring's pipeline is already filled.
pub const WARMUP_GENERATIONS: usize = 5;
/// Coordinator utilisation from which it counts as the bottleneck.
const BOTTLENECK_UTILISATION: f64 = 0.9;
/// A ring summary (bound, new plans) against a StepDone, in bytes and in handling cost.
const SUMMARY_FRACTION: f64 = 0.25;

/// Measured inputs.
#[derive(Serialize, Clone, Debug, Default)]
pub struct Measured {
    /// Seconds of one island's generation, as measured: samples[g][i] for generation g, island i.
    pub island_seconds: Vec<Vec<f64>>,
    /// Encoded bytes of a Step per island and of a StepDone per island (reports + snapshot).
    pub step_bytes_per_island: f64,
    pub done_bytes_per_island: f64,
    /// Coordinator CPU seconds to encode and send one Step message (fixed part) …
    pub send_seconds_per_message: f64,
    /// … and to decode/validate/merge one island's report.
    pub receive_seconds_per_island: f64,
    /// Driver seconds per generation per island (archive, routing, bound).
    pub driver_seconds_per_island: f64,
    /// One-way message latency model: latency_seconds + bytes * seconds_per_byte.
    pub latency_seconds: f64,
    pub seconds_per_byte: f64,
}

impl Measured {
    fn latency(&self, bytes: f64) -> f64 {
        self.latency_seconds + bytes * self.seconds_per_byte
    }
}

#[derive(Serialize, Clone, Copy, Debug, PartialEq, Eq)]
#[serde(rename_all = "kebab-case")]
pub enum Layout {
    Star,
    Ring,
}

#[derive(Serialize, Clone, Debug)]
pub struct Scenario {
    pub workers: usize,
    pub islands_per_worker: usize,
    pub threads: usize,
    pub layout: Layout,
    pub generations: usize,
    pub seed: u64,
}

#[derive(Serialize, Clone, Debug)]
pub struct Outcome {
    pub workers: usize,
    pub layout: Layout,
    pub islands: usize,
    /// Simulated wall seconds per generation (mean over measured generations).
    pub seconds_per_generation: f64,
    /// Island-generations per second.
    pub throughput: f64,
    /// throughput / (workers × the 1-worker throughput of the same layout and per-worker load).
    pub efficiency: f64,
    /// Fraction of simulated wall time the coordinator was busy (at most 1).
    pub coordinator_utilisation: f64,
    /// Mean fraction of wall time workers were idle (barrier, neighbours, coordinator).
    pub worker_idle: f64,
    /// Star: a StepDone's send to the next generation's first send. Ring: a summary's send to
    /// the coordinator having handled it.
    pub bound_lag_seconds: f64,
}

#[derive(Serialize, Clone, Debug)]
pub struct Study {
    pub islands_per_worker: usize,
    pub threads: usize,
    pub generations: usize,
    pub rows: Vec<Outcome>,
    pub star_bottleneck_at: Option<usize>,
    pub ring_bottleneck_at: Option<usize>,
}

/// Simulates one scenario; `efficiency` is against a 1-worker run of the same scenario.
pub fn simulate(m: &Measured, s: &Scenario) -> Outcome {
    let mut outcome = run(m, s, &Hooks::default());
    let one_worker = Scenario {
        workers: 1,
        ..s.clone()
    };
    let one_worker_throughput = run(m, &one_worker, &Hooks::default()).throughput;
    outcome.efficiency = ratio(
        outcome.throughput,
        outcome.workers as f64 * one_worker_throughput,
    );
    outcome
}

/// Every worker count × both layouts, with the coordinator's saturation point per layout.
pub fn study(
    m: &Measured,
    workers: &[usize],
    islands_per_worker: usize,
    threads: usize,
    generations: usize,
    seed: u64,
) -> Study {
    let mut rows = Vec::with_capacity(2 * workers.len());
    for layout in [Layout::Star, Layout::Ring] {
        let scenario = |workers| Scenario {
            workers,
            islands_per_worker,
            threads,
            layout,
            generations,
            seed,
        };
        // Each row reruns its cheap 1-worker baseline, so rows equal `simulate`'s outcomes.
        rows.extend(workers.iter().map(|&w| simulate(m, &scenario(w))));
    }
    let bottleneck_at = |layout| {
        let saturated = |r: &&Outcome| r.coordinator_utilisation >= BOTTLENECK_UTILISATION;
        let of_layout = rows.iter().filter(|r| r.layout == layout);
        of_layout.filter(saturated).map(|r| r.workers).min()
    };
    Study {
        islands_per_worker: islands_per_worker.max(1),
        threads: threads.max(1),
        generations: generations.max(1),
        star_bottleneck_at: bottleneck_at(Layout::Star),
        ring_bottleneck_at: bottleneck_at(Layout::Ring),
        rows,
    }
}

impl Study {
    pub fn print(&self) {
        println!(
            "Simulated scaling study: {} islands per worker on {} thread(s), {} generations \
             after {WARMUP_GENERATIONS} of warm-up",
            self.islands_per_worker, self.threads, self.generations
        );
        println!(
            "layout workers islands     ms/gen island-gen/s efficiency coord busy worker idle \
             bound lag ms"
        );
        for r in &self.rows {
            println!(
                "{:<6} {:>7} {:>7} {:>10.2} {:>12.1} {:>10.3} {:>9.1}% {:>10.1}% {:>12.3}",
                layout_name(r.layout),
                r.workers,
                r.islands,
                r.seconds_per_generation * 1e3,
                r.throughput,
                r.efficiency,
                r.coordinator_utilisation * 100.0,
                r.worker_idle * 100.0,
                r.bound_lag_seconds * 1e3
            );
        }
        println!("{}", self.saturation(Layout::Star, self.star_bottleneck_at));
        println!("{}", self.saturation(Layout::Ring, self.ring_bottleneck_at));
    }

    fn saturation(&self, layout: Layout, at: Option<usize>) -> String {
        let (name, busy) = (layout_name(layout), BOTTLENECK_UTILISATION);
        if let Some(w) = at {
            let percent = busy * 100.0;
            return format!(
                "{name}: the coordinator saturates (≥ {percent:.0}% busy) from {w} workers"
            );
        }
        let rows = self.rows.iter().filter(|r| r.layout == layout);
        let Some(largest) = rows.max_by_key(|r| r.workers) else {
            return format!("{name}: no rows");
        };
        let (w, u) = (largest.workers as f64, largest.coordinator_utilisation);
        let head = format!(
            "{name}: the coordinator does not saturate up to {w} workers ({:.1}% busy there)",
            u * 100.0
        );
        if u <= 0.0 {
            return head;
        }
        // Its work grows linearly with W. In the star it adds to the period (u = Wb / (Wb + rest));
        // in the ring the period stays put (u = Wb / period).
        let extrapolated = match layout {
            Layout::Star => w * busy / (1.0 - busy) * (1.0 - u) / u,
            Layout::Ring => w * busy / u,
        };
        // The knee: where the coordinator is busy half the time, throughput is half its
        // ceiling (in the star; the ring's period does not grow).
        let knee = match layout {
            Layout::Star => format!(
                ", half-busy (the throughput knee) from ≈ {:.0}",
                w * (1.0 - u) / u
            ),
            Layout::Ring => String::new(),
        };
        format!("{head}; extrapolated linearly, saturated from ≈ {extrapolated:.0} workers{knee}")
    }
}

fn layout_name(layout: Layout) -> &'static str {
    match layout {
        Layout::Star => "star",
        Layout::Ring => "ring",
    }
}

/// `a / b`, or 0 where `b` is not positive (a run whose every cost and time is zero).
fn ratio(a: f64, b: f64) -> f64 {
    if b > 0.0 {
        a / b
    } else {
        0.0
    }
}

/// Test-only distortions of the measured inputs; `simulate` and `study` use none.
#[derive(Default)]
struct Hooks {
    /// (worker, factor): that worker's island times are multiplied by factor.
    slow_worker: Option<(usize, f64)>,
}

/// The scenario with its counts clamped to at least 1.
fn clamped(s: &Scenario) -> Scenario {
    Scenario {
        workers: s.workers.max(1),
        islands_per_worker: s.islands_per_worker.max(1),
        threads: s.threads.max(1),
        generations: s.generations.max(1),
        ..s.clone()
    }
}

/// What the measured generations added up to.
#[derive(Default)]
struct Tally {
    start: f64,
    end: f64,
    coordinator_busy: f64,
    /// Worker-seconds from a worker's first island start to its last island's end.
    worker_busy: f64,
    bound_lag_total: f64,
    bound_lag_samples: usize,
    /// Ring only: when each worker ended its last generation.
    last_finishes: Vec<f64>,
}

fn run(m: &Measured, s: &Scenario, hooks: &Hooks) -> Outcome {
    let s = &clamped(s);
    let durations = draw_durations(m, s, hooks);
    let tally = match s.layout {
        Layout::Star => star(m, s, &durations),
        Layout::Ring => ring(m, s, &durations),
    };
    let islands = s.workers * s.islands_per_worker;
    let window = tally.end - tally.start;
    let worker_idle = if window > 0.0 {
        (1.0 - tally.worker_busy / (s.workers as f64 * window)).clamp(0.0, 1.0)
    } else {
        0.0
    };
    Outcome {
        workers: s.workers,
        layout: s.layout,
        islands,
        seconds_per_generation: window / s.generations as f64,
        throughput: ratio((islands * s.generations) as f64, window),
        efficiency: 0.0,
        coordinator_utilisation: ratio(tally.coordinator_busy, window).min(1.0),
        worker_idle,
        bound_lag_seconds: ratio(tally.bound_lag_total, tally.bound_lag_samples as f64),
    }
}

/// durations[g][w · I + i]: island i of worker w in generation g, warm-up included. Both layouts
/// draw in the same order, so one seed gives them the same island times.
fn draw_durations(m: &Measured, s: &Scenario, hooks: &Hooks) -> Vec<Vec<f64>> {
    let valid = |row: &Vec<f64>| -> Vec<f64> {
        row.iter()
            .copied()
            .filter(|t| t.is_finite() && *t >= 0.0)
            .collect()
    };
    let rows: Vec<Vec<f64>> = m.island_seconds.iter().map(valid).collect();
    let rows: Vec<&Vec<f64>> = rows.iter().filter(|row| !row.is_empty()).collect();
    let mut rng = ChaCha8Rng::seed_from_u64(s.seed);
    let mut draw = || match rows.len() {
        0 => 0.0,
        n => {
            let row = rows[rng.gen_range(0..n)];
            row[rng.gen_range(0..row.len())]
        }
    };
    let factor = |island: usize| match hooks.slow_worker {
        Some((w, f)) if island / s.islands_per_worker == w => f,
        _ => 1.0,
    };
    let islands = s.workers * s.islands_per_worker;
    (0..WARMUP_GENERATIONS + s.generations)
        .map(|_| (0..islands).map(|k| draw() * factor(k)).collect())
        .collect()
}

/// Total order on simulated seconds (all finite here) for heaps and sorts.
#[derive(Clone, Copy, PartialEq)]
struct Seconds(f64);

impl Eq for Seconds {}
impl PartialOrd for Seconds {
    fn partial_cmp(&self, other: &Self) -> Option<Ordering> {
        Some(self.cmp(other))
    }
}
impl Ord for Seconds {
    fn cmp(&self, other: &Self) -> Ordering {
        self.0.total_cmp(&other.0)
    }
}

/// When the last of `islands` ends, list-scheduled from `start` on `threads` threads.
fn list_schedule(start: f64, islands: &[f64], threads: usize) -> f64 {
    let mut free: BinaryHeap<Reverse<Seconds>> = (0..threads.min(islands.len()))
        .map(|_| Reverse(Seconds(start)))
        .collect();
    let mut end = start;
    for &island in islands {
        let Some(Reverse(Seconds(thread_free))) = free.pop() else {
            break;
        };
        end = end.max(thread_free + island);
        free.push(Reverse(Seconds(thread_free + island)));
    }
    end
}

/// One server, free from `free`, handling jobs in the given (arrival) order: completion times.
fn serve_in_order(mut free: f64, arrivals: impl Iterator<Item = f64>, service: f64) -> Vec<f64> {
    arrivals
        .map(|arrival| {
            free = free.max(arrival) + service;
            free
        })
        .collect()
}

fn star(m: &Measured, s: &Scenario, durations: &[Vec<f64>]) -> Tally {
    let (workers, ipw) = (s.workers, s.islands_per_worker as f64);
    let step_latency = m.latency(ipw * m.step_bytes_per_island);
    let done_latency = m.latency(ipw * m.done_bytes_per_island);
    let receive = ipw * m.receive_seconds_per_island;
    let driver = workers as f64 * ipw * m.driver_seconds_per_island;
    let mut tally = Tally::default();
    let mut generation_start = 0.0;
    for (g, islands) in durations.iter().enumerate() {
        if g == WARMUP_GENERATIONS {
            tally.start = generation_start;
        }
        let mut done_arrivals = Vec::with_capacity(workers);
        let mut done_sent = Vec::with_capacity(workers);
        let mut busy = 0.0;
        for (w, own) in islands.chunks(s.islands_per_worker).enumerate() {
            // Worker w's Step leaves after the coordinator's (w + 1)-th send.
            let step_arrival =
                generation_start + (w + 1) as f64 * m.send_seconds_per_message + step_latency;
            let finish = list_schedule(step_arrival, own, s.threads);
            busy += finish - step_arrival;
            done_sent.push(finish);
            done_arrivals.push((Seconds(finish + done_latency), w));
        }
        done_arrivals.sort_unstable();
        // Receiving starts only after the last send: the send loop does not interleave.
        let sends_end = generation_start + workers as f64 * m.send_seconds_per_message;
        let arrivals = done_arrivals.iter().map(|(arrival, _)| arrival.0);
        let handled = serve_in_order(sends_end, arrivals, receive);
        let next_start = handled.last().copied().unwrap_or(sends_end) + driver;
        if g >= WARMUP_GENERATIONS {
            tally.coordinator_busy += workers as f64 * (m.send_seconds_per_message + receive);
            tally.coordinator_busy += driver;
            tally.worker_busy += busy;
            tally.bound_lag_total += done_sent.iter().map(|sent| next_start - sent).sum::<f64>();
            tally.bound_lag_samples += workers;
        }
        generation_start = next_start;
    }
    tally.end = generation_start;
    tally
}

/// A ring worker's summary to the coordinator.
struct Summary {
    arrival: Seconds,
    generation: usize,
    worker: usize,
    sent: f64,
}

fn ring(m: &Measured, s: &Scenario, durations: &[Vec<f64>]) -> Tally {
    let (workers, ipw) = (s.workers, s.islands_per_worker as f64);
    let migrant_latency = match workers {
        1 => 0.0,
        _ => m.latency(ipw * m.step_bytes_per_island),
    };
    let summary_latency = m.latency(ipw * m.done_bytes_per_island * SUMMARY_FRACTION);
    let mut tally = Tally::default();
    let mut finish = vec![0.0; workers];
    let mut summaries = Vec::with_capacity(durations.len() * workers);
    for (g, islands) in durations.iter().enumerate() {
        // Starts read the predecessor's previous finish, which this loop overwrites.
        let previous = finish.clone();
        for (w, own) in islands.chunks(s.islands_per_worker).enumerate() {
            let predecessor = (w + workers - 1) % workers;
            let migrants_in = if g == 0 {
                0.0
            } else {
                previous[predecessor] + migrant_latency
            };
            let start = previous[w].max(migrants_in);
            finish[w] = list_schedule(start, own, s.threads);
            if g >= WARMUP_GENERATIONS {
                tally.worker_busy += finish[w] - start;
            }
            summaries.push(Summary {
                arrival: Seconds(finish[w] + summary_latency),
                generation: g,
                worker: w,
                sent: finish[w],
            });
        }
        if g + 1 == WARMUP_GENERATIONS {
            tally.start = latest(&finish);
        }
    }
    tally.end = latest(&finish);
    tally.last_finishes = finish;
    let service = ipw * m.receive_seconds_per_island * SUMMARY_FRACTION;
    serve_summaries(&mut summaries, service, &mut tally);
    tally
}

/// Runs the coordinator's queue over every summary and tallies the measured ones.
fn serve_summaries(summaries: &mut [Summary], service: f64, tally: &mut Tally) {
    summaries.sort_unstable_by_key(|s| (s.arrival, s.generation, s.worker));
    let arrivals = summaries.iter().map(|s| s.arrival.0);
    let handled = serve_in_order(0.0, arrivals, service);
    for (summary, handled) in summaries.iter().zip(handled) {
        if summary.generation >= WARMUP_GENERATIONS {
            tally.coordinator_busy += service;
            tally.bound_lag_total += handled - summary.sent;
            tally.bound_lag_samples += 1;
        }
    }
}

fn latest(times: &[f64]) -> f64 {
    times.iter().copied().fold(0.0, f64::max)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every island takes `seconds`; no communication or coordinator cost.
    fn constant(seconds: f64) -> Measured {
        let island_seconds = vec![vec![seconds]];
        Measured {
            island_seconds,
            ..Measured::default()
        }
    }

    fn scenario(workers: usize, islands_per_worker: usize, layout: Layout) -> Scenario {
        let (threads, generations, seed) = (1, 20, 7);
        Scenario {
            workers,
            islands_per_worker,
            threads,
            layout,
            generations,
            seed,
        }
    }

    fn close(a: f64, b: f64) -> bool {
        (a - b).abs() < 1e-12
    }

    #[test]
    fn free_communication_gives_ceil_islands_over_threads_times_c() {
        for (islands, threads) in [(4, 1), (4, 3), (5, 2), (3, 8)] {
            for workers in [1, 8, 64] {
                let s = Scenario {
                    threads,
                    ..scenario(workers, islands, Layout::Star)
                };
                let out = simulate(&constant(0.5), &s);
                let rounds = islands.div_ceil(threads) as f64;
                assert_eq!(
                    out.seconds_per_generation,
                    rounds * 0.5,
                    "I={islands} T={threads}"
                );
                assert!(close(out.efficiency, 1.0), "efficiency {}", out.efficiency);
                assert_eq!((out.coordinator_utilisation, out.worker_idle), (0.0, 0.0));
            }
        }
    }

    #[test]
    fn star_coordinator_saturates_but_ring_period_ignores_coordinator_costs() {
        let mut m = constant(0.001);
        m.send_seconds_per_message = 10e-6;
        m.receive_seconds_per_island = 100e-6;
        m.driver_seconds_per_island = 5e-6;
        let s = study(&m, &[1, 2, 8, 64, 512], 1, 1, 20, 1);
        let (star, ring): (Vec<&Outcome>, Vec<&Outcome>) =
            s.rows.iter().partition(|r| r.layout == Layout::Star);
        let busy: Vec<f64> = star.iter().map(|r| r.coordinator_utilisation).collect();
        assert!(busy.windows(2).all(|p| p[1] > p[0]), "star busy {busy:?}");
        // W = 64: sends end at 0.64 ms, StepDones arrive from 1.01 ms, 64 × 0.1 ms of receives,
        // 0.32 ms of driver: busy 7.36 of 7.73 ms (95%). W = 8: 0.92 of 1.85 ms.
        assert_eq!(s.star_bottleneck_at, Some(64), "star busy {busy:?}");
        for r in &ring {
            // The same float sums at every W, so exactly the 1-worker period.
            assert_eq!(r.seconds_per_generation, ring[0].seconds_per_generation);
            assert!(
                close(r.seconds_per_generation, 0.001),
                "{} workers",
                r.workers
            );
        }
        // Its coordinator saturates too, but only the bound lags (a growing backlog).
        assert_eq!(s.ring_bottleneck_at, Some(64));
        assert!(ring[4].bound_lag_seconds > 10.0 * ring[3].bound_lag_seconds);
    }

    #[test]
    fn a_slow_ring_worker_sets_the_whole_rings_pace() {
        let (c, latency) = (0.01, 1e-4);
        let m = Measured {
            latency_seconds: latency,
            ..constant(c)
        };
        let s = Scenario {
            generations: 40,
            ..scenario(8, 1, Layout::Ring)
        };
        let slow = Hooks {
            slow_worker: Some((3, 2.0)),
        };
        // No faster than worker 3 alone (2c per generation), and no slower.
        let out = run(&m, &s, &slow);
        assert!(close(out.seconds_per_generation, 2.0 * c), "{out:?}");
        // Pipelined behind it, worker 3 + j ends each generation j · (c - latency) before it;
        // free-running, the others would have ended all 45 generations by 45 · (c + latency).
        let tally = ring(&m, &s, &draw_durations(&m, &s, &slow));
        let slowest = tally.last_finishes[3];
        for (w, end) in tally.last_finishes.iter().enumerate() {
            let hops = (w + 8 - 3) % 8;
            assert!(
                close(*end, slowest - hops as f64 * (c - latency)),
                "worker {w}: {end}"
            );
        }
        let fair = run(&m, &s, &Hooks::default());
        assert!(close(fair.seconds_per_generation, c + latency), "{fair:?}");
    }

    fn spread() -> Measured {
        let row = |g: usize| (0..8).map(move |i| 0.02 + 0.001 * ((g * 8 + i) % 7) as f64);
        let island_seconds = (0..6).map(|g| row(g).collect()).collect();
        Measured {
            island_seconds,
            ..Measured::default()
        }
    }

    #[test]
    fn same_seed_same_outcome_and_one_worker_is_fully_efficient() {
        let s = Scenario {
            threads: 2,
            ..scenario(8, 4, Layout::Ring)
        };
        let first = format!("{:?}", simulate(&spread(), &s));
        assert_eq!(first, format!("{:?}", simulate(&spread(), &s)));
        let reseeded = format!("{:?}", simulate(&spread(), &Scenario { seed: 8, ..s }));
        assert_ne!(first, reseeded);
        let st = study(&spread(), &[1, 8], 4, 2, 20, 3);
        for r in st.rows.iter().filter(|r| r.workers == 1) {
            assert_eq!(r.efficiency, 1.0, "{:?}", r.layout);
        }
    }

    #[test]
    fn hand_computed_two_workers() {
        let m = Measured {
            island_seconds: vec![vec![0.010]],
            step_bytes_per_island: 1000.0,
            done_bytes_per_island: 2000.0,
            send_seconds_per_message: 0.001,
            receive_seconds_per_island: 0.002,
            driver_seconds_per_island: 0.0005,
            latency_seconds: 0.0001,
            seconds_per_byte: 1e-6,
        };
        // Star, in ms: Step latency 0.1 + 1 = 1.1, StepDone latency 0.1 + 2 = 2.1.
        // Sends end at 1 and 2; Steps arrive at 2.1 and 3.1; islands end at 12.1 and 13.1;
        // StepDones arrive at 14.2 and 15.2. Receives: 14.2→16.2, 16.2→18.2; driver 2 × 0.5 = 1
        // → the next generation starts at 19.2. Busy 2 + 4 + 1 = 7 of 19.2.
        // Bound lag: (19.2 - 12.1 + 19.2 - 13.1) / 2 = 6.6.
        let star = simulate(&m, &scenario(2, 1, Layout::Star));
        assert!(close(star.seconds_per_generation, 0.0192), "{star:?}");
        assert!(close(star.coordinator_utilisation, 7.0 / 19.2));
        assert!(close(star.bound_lag_seconds, 0.0066));
        // Worker 0 twice as slow: its StepDone (at 24.2) is handled after worker 1's (15.2 →
        // 17.2), 24.2 → 26.2, then the driver: 27.2 (29.2 if handled in sending order).
        let slow = run(
            &m,
            &scenario(2, 1, Layout::Star),
            &Hooks {
                slow_worker: Some((0, 2.0)),
            },
        );
        assert!(close(slow.seconds_per_generation, 0.0272), "{slow:?}");
        // Sends of 20 ms, receives of 5 ms, worker 1's island free: worker 0's StepDone arrives
        // at 33.2, during the second send, so is handled 40 → 45; worker 1's (sent at 41.1,
        // arrives 43.2) 45 → 50; driver → 51 (49.2 if the coordinator could receive while sending).
        let slow_sends = Measured {
            send_seconds_per_message: 0.02,
            receive_seconds_per_island: 0.005,
            ..m.clone()
        };
        let fast = Hooks {
            slow_worker: Some((1, 0.0)),
        };
        let sending = run(&slow_sends, &scenario(2, 1, Layout::Star), &fast);
        assert!(close(sending.seconds_per_generation, 0.051), "{sending:?}");
        // Ring: a worker waits for its predecessor's migrants, which end together with its own
        // island and take 1.1 ms: 10 + 1.1 = 11.1 per generation. Summaries (500 bytes: 0.6 ms
        // latency) arrive together and take 0.5 ms each: lags 0.6 + 0.5 and 0.6 + 1.0, mean
        // 1.35 ms; busy 2 × 0.5 = 1 of 11.1.
        let ring = simulate(&m, &scenario(2, 1, Layout::Ring));
        assert!(close(ring.seconds_per_generation, 0.0111), "{ring:?}");
        assert!(close(ring.bound_lag_seconds, 0.00135));
        assert!(close(ring.coordinator_utilisation, 1.0 / 11.1));
    }

    #[test]
    fn empty_samples_and_zero_counts_do_not_panic() {
        let m = Measured {
            island_seconds: vec![vec![], vec![]],
            ..Measured::default()
        };
        let s = Scenario {
            generations: 0,
            ..scenario(0, 0, Layout::Ring)
        };
        let out = simulate(&m, &s);
        assert_eq!(
            (out.workers, out.throughput, out.worker_idle),
            (1, 0.0, 0.0)
        );
        study(&m, &[], 1, 1, 1, 0).print();
    }
}
