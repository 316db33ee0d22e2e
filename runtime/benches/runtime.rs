//! Bench: the runtime's hot path, release build.
//!
//! `cargo bench -p bk-runtime --bench runtime [-- --jitter-ticks N]` prints
//! - the batch-1 MLP forward of the paper's actor (105 → 512 → 256 → 128 → 23)
//!   against a naive triple loop over the same weights, and the runtime's
//!   forward (packed weights) with every kernel this CPU has (`--forward-only`
//!   stops there: the side-by-side benchmark uses it);
//! - the controller tick (policy every 4th tick);
//! - with `--jitter-ticks N` (default 2,000): the live loop on absolute
//!   deadlines over iceoryx2 for N ticks (a feeder thread publishes low and
//!   ball state at 400 Hz): wake-up latency p50 / p99 / p99.9 / max and overruns.
//!   Run another load on both cores at the same time to measure under load;
//!   `--fifo P` runs the loop thread with mlockall and SCHED_FIFO priority P.

use bk_firmware_config::{DeploymentConfig, G1_SIM_TOML, ServiceNames};
use bk_runtime::clock::MonotonicClock;
use bk_runtime::ipc::{LiveInputs, create_node, publisher, spawn_publisher};
use bk_runtime::policy::synthetic_policy_bytes;
use bk_runtime::run::{RunLimits, RunReport, run_loop};
use bk_runtime::{Controller, ControllerConfig, FrozenPolicy, TickInputs};
use bk_shared::action::{ACTION_DIM, ActionOrigin};
use bk_shared::ipc::{BallState, LowState};
use bk_shared::joints::{DEFAULT_POSE, NUM_JOINTS};
use bk_shared::mlp::packed::Kernel;
use bk_shared::mlp::{self, Activation};
use bk_shared::observation::OBS_DIM;
use std::hint::black_box;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

const WIDTHS: [usize; 5] = [OBS_DIM, 512, 256, 128, ACTION_DIM];

fn naive_forward(widths: &[usize], params: &[f32], input: &[f32], out: &mut [f32]) {
    let mut x = input.to_vec();
    let mut off = 0;
    for l in 0..widths.len() - 1 {
        let (n_in, n_out) = (widths[l], widths[l + 1]);
        let mut y = vec![0.0f32; n_out];
        for o in 0..n_out {
            let mut acc = params[off + n_in * n_out + o];
            for i in 0..n_in {
                acc += params[off + o * n_in + i] * x[i];
            }
            y[o] = if l + 2 < widths.len() {
                mlp::elu(acc)
            } else {
                acc
            };
        }
        off += n_in * n_out + n_out;
        x = y;
    }
    out.copy_from_slice(&x);
}

fn percentile(sorted: &[f64], q: f64) -> f64 {
    sorted[((q * (sorted.len() - 1) as f64).round() as usize).min(sorted.len() - 1)]
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let jitter_ticks: u64 = args
        .iter()
        .position(|a| a == "--jitter-ticks")
        .and_then(|i| args.get(i + 1))
        .and_then(|v| v.parse().ok())
        .unwrap_or(2_000);
    let fifo: u32 = args
        .iter()
        .position(|a| a == "--fifo")
        .and_then(|i| args.get(i + 1))
        .and_then(|v| v.parse().ok())
        .unwrap_or(0);
    let forward_only = args.iter().any(|a| a == "--forward-only");

    // MLP, batch 1.
    let frames: Vec<[f32; NUM_JOINTS]> = vec![DEFAULT_POSE; 30_000];
    let bytes = synthetic_policy_bytes(
        &WIDTHS,
        ActionOrigin::ReferencePose,
        Some((50.0, &frames[..])),
        7,
        0.02,
    )
    .unwrap();
    let view = bk_shared::policy::PolicyView::parse(&bytes).unwrap();
    let mut params = vec![0.0; view.params.len()];
    view.params.copy_to(&mut params).unwrap();
    let input: Vec<f32> = (0..OBS_DIM).map(|i| (i as f32 * 0.1).sin()).collect();
    let mut scratch = vec![0.0; mlp::scratch_len(&WIDTHS)];
    let mut out = [0.0f32; ACTION_DIM];
    let time = |f: &mut dyn FnMut()| {
        let mut t = Vec::with_capacity(5000);
        for _ in 0..5000 {
            let s = Instant::now();
            f();
            t.push(s.elapsed().as_secs_f64() * 1e6);
        }
        t.sort_by(f64::total_cmp);
        (percentile(&t, 0.5), percentile(&t, 0.99))
    };
    let (ref50, ref99) = time(&mut || {
        mlp::forward(
            &WIDTHS,
            Activation::Elu,
            &params,
            black_box(&input),
            &mut scratch,
            &mut out,
        )
        .unwrap();
        black_box(&out);
    });
    let mut out2 = [0.0f32; ACTION_DIM];
    let (naive50, naive99) = time(&mut || {
        naive_forward(&WIDTHS, &params, black_box(&input), &mut out2);
        black_box(&out2);
    });
    println!(
        "mlp forward (105-512-256-128-23, batch 1), reference dot-product forward: p50 {ref50:.1} us, p99 {ref99:.1} us; naive loop p50 {naive50:.1} us, p99 {naive99:.1} us; budget 1% of 20 ms = 200 us"
    );
    // The runtime's forward (normalisation + packed MLP), each kernel this CPU has.
    let obs: [f32; OBS_DIM] = std::array::from_fn(|i| input[i]);
    let detected = FrozenPolicy::from_bytes(&bytes).unwrap().kernel();
    for kernel in Kernel::available().into_iter().flatten() {
        let mut policy = FrozenPolicy::from_bytes(&bytes)
            .unwrap()
            .with_kernel(kernel);
        let mut action = [0.0f32; ACTION_DIM];
        let (p50, p99) = time(&mut || {
            policy.act(black_box(&obs), &mut action);
            black_box(&action);
        });
        let mark = if kernel == detected {
            " (chosen at start-up)"
        } else {
            ""
        };
        println!(
            "runtime forward [{}]{mark}: p50 {p50:.2} us, p99 {p99:.2} us",
            kernel.name()
        );
    }
    if forward_only {
        return;
    }

    // The controller tick.
    let mut cfg = DeploymentConfig::parse(G1_SIM_TOML, "g1-sim.toml").unwrap();
    cfg.control.soft_start_s = 0.05;
    let ccfg = ControllerConfig::from_deployment(&cfg);
    let mut controller = Controller::new(ccfg.clone(), FrozenPolicy::from_bytes(&bytes).unwrap());
    let mut low = LowState::new();
    low.joint_pos = DEFAULT_POSE;
    let ball = BallState {
        valid: 1,
        ..BallState::new()
    };
    let mut ticks = Vec::with_capacity(100_000);
    for k in 0..100_000u64 {
        low.sequence = k;
        let inputs = TickInputs {
            now_ns: k * 5_000_000,
            low_state: Some(low),
            ball_state: Some(ball),
            operator: None,
            many_sources: 0,
        };
        let s = Instant::now();
        black_box(controller.tick(black_box(&inputs)));
        ticks.push(s.elapsed().as_secs_f64() * 1e6);
    }
    ticks.sort_by(f64::total_cmp);
    println!(
        "controller tick (100000 ticks, policy every 4th): p50 {:.1} us, p99 {:.1} us, max {:.1} us",
        percentile(&ticks, 0.5),
        percentile(&ticks, 0.99),
        ticks[ticks.len() - 1]
    );

    // The live loop over iceoryx2 on absolute deadlines.
    let tag = format!("bk_bench_{}", std::process::id());
    let services = ServiceNames::under(&tag);
    let stop_pub = Arc::new(AtomicBool::new(false));
    let (mut outbox, handle, _stats) =
        spawn_publisher(&services, &format!("{tag}_pub"), stop_pub.clone()).unwrap();
    let feeding = Arc::new(AtomicBool::new(true));
    let feeder = {
        let services = services.clone();
        let feeding = feeding.clone();
        let tag = tag.clone();
        std::thread::spawn(move || {
            let node = create_node(&format!("{tag}_feed")).unwrap();
            let lp = publisher::<LowState>(&node, &services.low_state).unwrap();
            let bp = publisher::<BallState>(&node, &services.ball_state).unwrap();
            let mut seq = 0;
            while feeding.load(Ordering::Relaxed) {
                seq += 1;
                let mut low = LowState::new();
                low.sequence = seq;
                low.joint_pos = DEFAULT_POSE;
                let _ = lp.send_copy(low);
                let _ = bp.send_copy(BallState {
                    valid: 1,
                    sequence: seq,
                    ..BallState::new()
                });
                std::thread::sleep(std::time::Duration::from_micros(2500));
            }
        })
    };
    std::thread::sleep(std::time::Duration::from_millis(100));
    let mut inputs = LiveInputs::open(&services, &format!("{tag}_rt")).unwrap();
    inputs.connect();
    let mut controller = Controller::new(ccfg, FrozenPolicy::from_bytes(&bytes).unwrap());
    let mut report = RunReport::new();
    if fifo > 0 {
        let rt = bk_firmware_config::RealtimeConfig {
            lock_memory: true,
            sched_fifo_priority: fifo,
            cpu: None,
        };
        for line in bk_runtime::realtime::apply(&rt).lines(&rt) {
            println!("realtime: {line}");
        }
    }
    let stop = AtomicBool::new(false);
    run_loop(
        &mut controller,
        &mut MonotonicClock,
        &mut inputs,
        &mut outbox,
        &stop,
        RunLimits {
            max_ticks: Some(jitter_ticks),
            shutdown_ticks: 0,
        },
        &mut report,
    );
    feeding.store(false, Ordering::Relaxed);
    stop_pub.store(true, Ordering::Release);
    handle.thread().unpark();
    let _ = handle.join();
    let _ = feeder.join();
    println!(
        "live loop over iceoryx2, {} ticks at 200 Hz: wake latency {}; tick work {}; overruns {}; final mode {:?}",
        report.ticks,
        report.wake_latency.summary(),
        report.tick_work.summary(),
        report.overruns,
        report.final_mode
    );
}
