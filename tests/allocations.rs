//! Allocations in the steady loop: after the world has settled, this crate's part of a physics
//! step (pneumatic pre- and post-step, operator force, the full `Simulation::step` bookkeeping,
//! the trace row with the contact read-out) must not allocate beyond what Rapier's API itself
//! does when a body is touched. Counted with a global allocator that counts every allocation of
//! this test process; Rapier's step and its modified-body list are counted on their own so that
//! a dependency's allocations neither hide nor fake ours.

use pneumatic_teleop::scenario::{Scenario, Simulation};
use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicUsize, Ordering};

struct Counting;
static ALLOCS: AtomicUsize = AtomicUsize::new(0);

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        ALLOCS.fetch_add(1, Ordering::Relaxed);
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        ALLOCS.fetch_add(1, Ordering::Relaxed);
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

fn count(f: impl FnOnce()) -> usize {
    let a = ALLOCS.load(Ordering::SeqCst);
    f();
    ALLOCS.load(Ordering::SeqCst) - a
}

#[test]
fn steady_loop_allocates_nothing_outside_rapier() {
    let sc = Scenario::default_wall().unwrap();
    let mut sim = Simulation::new(&sc).unwrap();
    while sim.time < 2.5 {
        sim.step();
    }
    // The step's phases, as `Simulation::step` runs them, each counted.
    let n = 1000;
    let (mut ours, mut rapier) = (0, 0);
    let master = sim.channel().master;
    for _ in 0..n {
        ours += count(|| {
            let w = &mut sim.world;
            sim.rig.system.pre_step(
                &w.integration_parameters,
                &mut w.bodies,
                &mut w.impulse_joints,
                &mut w.multibody_joints,
            );
            sim.rig.system.add_rod_force(&mut w.bodies, master, 1.0);
        });
        rapier += count(|| sim.world.step());
        ours += count(|| {
            let w = &sim.world;
            sim.rig
                .system
                .post_step(&w.bodies, &w.impulse_joints, &w.multibody_joints);
            std::hint::black_box(sim.row());
        });
    }
    // Rapier's price for touching any body between steps: `RigidBodySet::get_mut` pushes the
    // handle onto a modified list that the previous step took with `mem::take`, so the first
    // push of every step allocates (applying a force needs `get_mut`). Measured the same way.
    let rod = sim.system().generators[master].rod;
    let mut touch = 0;
    for _ in 0..n {
        sim.world.step();
        touch += count(|| {
            std::hint::black_box(sim.world.bodies.get_mut(rod));
        });
    }
    // And the whole step through the public API, whose only allocations may be Rapier's.
    let full = count(|| {
        for _ in 0..n {
            std::hint::black_box(sim.step());
        }
    });
    println!(
        "allocations per step: ours {}, of which Rapier's modified list {}; Rapier's step {}; \
         Simulation::step {}",
        ours as f64 / n as f64,
        touch as f64 / n as f64,
        rapier as f64 / n as f64,
        full as f64 / n as f64
    );
    assert!(
        ours <= touch,
        "pneumatics, operator and read-out allocated {ours} times in {n} steps, more than the \
         {touch} of Rapier's modified-body list"
    );
    assert!(
        full <= rapier + touch,
        "Simulation::step allocated {full} times in {n} steps; Rapier's step {rapier} + list {touch}"
    );
}
