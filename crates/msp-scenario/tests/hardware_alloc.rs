//! The hardware loop allocates nothing per cycle: the client's allocations, counted on its
//! own thread (the simulated controller serves from another), are the same for a run of
//! 0.4 s and one of 1.2 s (their setup), whatever the cycles between.

#![allow(unsafe_code, clippy::unwrap_used, clippy::expect_used)]

use std::alloc::{GlobalAlloc, Layout, System};
use std::net::{IpAddr, Ipv4Addr};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};

use msp_scenario::RobotKind;
use msp_scenario::link::hardware::{HardwareConfig, run_hardware};
use msp_scenario::link::{sim_spec, simulated_controller};
use msp_ur3::sim::server::{Pacing, Ports, ServerConfig, SimServer};
use msp_ur3::sim::{Generation, SimConfig};

struct Counting;
static ALLOCATIONS: AtomicUsize = AtomicUsize::new(0);

thread_local! {
    /// Whether this thread's allocations are counted (const-initialised: reading it never
    /// allocates, so the allocator may).
    static COUNTED: std::cell::Cell<bool> = const { std::cell::Cell::new(false) };
}

// SAFETY: forwards to the system allocator and only counts calls.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        if COUNTED.try_with(std::cell::Cell::get).unwrap_or(false) {
            ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
        }
        // SAFETY: same contract as the caller's.
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: same contract as the caller's.
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        if COUNTED.try_with(std::cell::Cell::get).unwrap_or(false) {
            ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
        }
        // SAFETY: same contract as the caller's.
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

/// The client's allocations over a lock-step run of `duration_s` (too short to finish: it
/// ends at its time), and the cycles it ran.
fn allocations(duration_s: f64) -> (usize, u64) {
    let host = IpAddr::V4(Ipv4Addr::LOCALHOST);
    let spec = msp_scenario::RunSpec {
        duration_s,
        ..sim_spec(RobotKind::Ur3e, 2)
    };
    let sim = simulated_controller(&spec, SimConfig::new(Generation::ESeries).running()).unwrap();
    let mut server = SimServer::bind(
        sim,
        ServerConfig {
            host,
            ports: Ports::ephemeral(),
            pacing: Pacing::LockStep,
            netft: None,
            camera: Some(0),
        },
    )
    .unwrap();
    let p = server.ports();
    let config = HardwareConfig {
        rtde_port: p.rtde,
        dashboard_port: p.dashboard,
        script_port: p.script,
        camera_port: server.camera_port(),
        enable_motion: true,
        ..HardwareConfig::dry_run(host)
    };
    let stop = Arc::new(AtomicBool::new(false));
    let flag = Arc::clone(&stop);
    let handle = std::thread::spawn(move || server.run(&flag, &mut |_| {}).unwrap());
    // The record's buffer holds the whole run up front: its growth is not the loop's.
    let mut record: Vec<u8> = Vec::with_capacity(64 << 20);
    let counted = std::thread::spawn(move || {
        COUNTED.with(|c| c.set(true));
        let before = ALLOCATIONS.load(Ordering::Relaxed);
        let outcome = run_hardware(&spec, &config, &mut record, &mut |_| {}).unwrap();
        let n = ALLOCATIONS.load(Ordering::Relaxed) - before;
        COUNTED.with(|c| c.set(false));
        (n, outcome)
    });
    let (n, outcome) = counted.join().unwrap();
    stop.store(true, Ordering::Relaxed);
    handle.join().unwrap();
    assert_eq!(outcome.decision, None, "the run ends at its time");
    (n, outcome.stepped)
}

#[test]
fn a_longer_run_allocates_no_more_than_a_shorter_one() {
    let (short, short_cycles) = allocations(0.4);
    let (long, long_cycles) = allocations(1.2);
    eprintln!("{short} allocations over {short_cycles} cycles, {long} over {long_cycles} cycles");
    assert!(
        long_cycles >= short_cycles + 350,
        "{short_cycles} {long_cycles}"
    );
    // The same setup, and nothing per cycle.
    assert_eq!(
        long,
        short,
        "{} more cycles allocated {} more times",
        long_cycles - short_cycles,
        long.saturating_sub(short)
    );
}
