//! One rig in a headless Bevy app (issue 24): the cost of one game frame at 64 Hz with the rig's
//! 1 kHz loop inside it (multirate, multibody and impulse joints), beside the cost of the same
//! 15.625 ms of simulated time with the whole world stepped at 1 kHz (16 frames of
//! `RigStepping::GameStep`). The slave presses on a wall (a fixed game collider) and a free box
//! sits beside the tool as a dynamic game body, so proxies of both kinds are in play.
//!
//! `cargo bench --features bevy --bench bevy_frame`. Target (issue 24): ≤ 0.5 ms per 64 Hz frame
//! on the 2-core development machine.

use bevy::prelude::*;
use bevy::time::TimeUpdateStrategy;
use bevy_rapier3d::prelude::*;
use criterion::{criterion_group, criterion_main, Criterion};
use pneumatic_teleop::bevy_plugin::{
    spawn_teleop_rig, OperatorInput, PneumaticTeleopPlugin, RigStepping, TeleopRigSpec,
};
use pneumatic_teleop::rig::build::JointMode;
use std::time::Duration;

/// A settled app: the rig pressing on a wall at world x of its slave's face, stepped `dt` per
/// update.
fn app(stepping: RigStepping, hz: f64) -> App {
    let mut app = App::new();
    app.add_plugins((MinimalPlugins, TransformPlugin));
    app.add_plugins(
        RapierPhysicsPlugin::<NoUserData>::default()
            .in_fixed_schedule()
            .with_custom_initialization(
                RapierContextInitialization::InitializeDefaultRapierContext {
                    integration_parameters: Default::default(),
                    rapier_configuration: RapierConfiguration {
                        gravity: Vec3::new(0.0, 0.0, -9.81),
                        ..RapierConfiguration::new(1.0)
                    },
                },
            ),
    );
    app.add_plugins(PneumaticTeleopPlugin::with_rate(hz));
    app.insert_resource(TimeUpdateStrategy::ManualDuration(Duration::from_secs_f64(
        1.0 / hz,
    )));
    let mut spec = TeleopRigSpec::default_rig().unwrap();
    spec.stepping = stepping;
    let world = app.world_mut();
    let rig = {
        let mut commands = world.commands();
        spawn_teleop_rig(&mut commands, &spec).unwrap()
    };
    world.flush();
    world
        .entity_mut(rig)
        .insert(OperatorInput::HandPosition { x_h: 0.2, v_h: 0.0 });
    // The slave's face at x_s = 0.16 m (urdf/teleop_5m.urdf: barrel at −0.3375 m, face 0.43 m).
    let face = -0.3375 + 0.16 + 0.43;
    world.spawn((
        RigidBody::Fixed,
        Collider::cuboid(0.05, 0.1, 0.1),
        Transform::from_xyz(face + 0.05, -0.25, 0.3),
    ));
    world.spawn((
        RigidBody::Dynamic,
        Collider::cuboid(0.02, 0.02, 0.02),
        Transform::from_xyz(face - 0.05, -0.25 + 0.08, 0.3),
        GravityScale(0.0),
    ));
    for _ in 0..(2.0 * hz) as usize {
        app.update();
    }
    app
}

fn bench_frame(c: &mut Criterion) {
    let mut g = c.benchmark_group("bevy_game_frame_64hz");
    let multirate = |joints| RigStepping::Multirate {
        max_step: 1e-3,
        joints,
    };
    let mut mb = app(multirate(JointMode::Multibody), 64.0);
    g.bench_function("multirate_multibody_16x1ms", |b| b.iter(|| mb.update()));
    let mut imp = app(multirate(JointMode::Impulse), 64.0);
    g.bench_function("multirate_impulse_16x1ms", |b| b.iter(|| imp.update()));
    // The same simulated time with the whole world at 1 kHz: 16 updates of 1/1024 s.
    let mut kilo = app(RigStepping::GameStep, 1024.0);
    g.bench_function("game_step_world_at_1khz_16_frames", |b| {
        b.iter(|| {
            for _ in 0..16 {
                kilo.update();
            }
        })
    });
    g.finish();
}

criterion_group!(benches, bench_frame);
criterion_main!(benches);
