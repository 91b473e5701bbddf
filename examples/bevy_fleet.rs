//! A fleet of pneumatic teleoperation rigs in one Bevy world at the game's own 64 Hz: eight of
//! the paper's 5 m rigs side by side, each running its own 1 kHz loop inside every game step
//! (multirate stepping, `docs/bevy.md`), each slave pushed by a scripted hand into a wall (an
//! ordinary bevy_rapier collider) at a different distance, so the fleet shows the rig's felt
//! force rising with the hand's travel past the wall: `k_h·K_s/(k_h + K_s)·(x_h − x_wall)` in
//! steady contact. The HUD lists each rig's felt and contact forces and flags contact above
//! 0.1 N.
//!
//! Run: `cargo run --features bevy_render --example bevy_fleet`
//!
//! `--screenshot PATH --frames N`: 1/60 s of simulated time per frame, a PNG of frame N, then
//! exit (`scripts/gallery.sh`).

#[path = "shared/window.rs"]
mod window;

use bevy::prelude::*;
use bevy::time::TimeUpdateStrategy;
use bevy_rapier3d::prelude::*;
use pneumatic_teleop::bevy_plugin::visuals::PneumaticTeleopVisualsPlugin;
use pneumatic_teleop::bevy_plugin::{
    spawn_teleop_rig, PneumaticTeleopPlugin, ScriptedOperator, TeleopReadout, TeleopRigSpec,
    CONTACT_DISPLAY_THRESHOLD_N,
};
use pneumatic_teleop::scenario::config::{Drive, Profile};
use std::f32::consts::FRAC_PI_2;
use std::time::Duration;

/// Rigs in the fleet.
const N: usize = 8;
/// Spacing between rigs along the world z axis [m].
const SPACING: f32 = 0.9;
/// urdf/teleop_5m.urdf: slave barrel at x = −0.3375 m, end-effector face 0.43 m along the rod,
/// slave axis at (y, z) = (−0.25, 0.3) in the rig's z-up frame.
const SLAVE_BARREL_X: f32 = -0.3375;
const EE_FRONT: f32 = 0.43;
const SLAVE_YZ: (f32, f32) = (-0.25, 0.3);

/// Which rig of the fleet a readout belongs to.
#[derive(Component)]
struct FleetIndex(usize);

fn rig_to_world() -> Quat {
    Quat::from_rotation_x(-FRAC_PI_2)
}

fn main() {
    let shot = window::shot_plan(240);
    let mut app = App::new();
    app.add_plugins(window::window_plugins("pneumatic_teleop — a fleet of rigs"))
        .add_plugins(RapierPhysicsPlugin::<NoUserData>::default().in_fixed_schedule())
        .add_plugins(PneumaticTeleopPlugin::default())
        .add_plugins(PneumaticTeleopVisualsPlugin::default())
        .insert_resource(ClearColor(Color::srgb(0.08, 0.09, 0.11)))
        .add_systems(Startup, setup)
        .add_systems(Update, hud);
    if let Some(plan) = shot {
        app.insert_resource(TimeUpdateStrategy::ManualDuration(Duration::from_secs_f64(
            1.0 / 60.0,
        )))
        .insert_resource(plan)
        .add_systems(Update, window::screenshot);
    }
    app.run();
}

fn setup(
    mut commands: Commands,
    mut meshes: ResMut<Assets<Mesh>>,
    mut materials: ResMut<Assets<StandardMaterial>>,
) {
    let wall_mesh = meshes.add(Cuboid::new(0.1, 0.2, 0.2));
    let wall_material = materials.add(Color::srgba(0.55, 0.6, 0.7, 0.8));
    for i in 0..N {
        // Each rig in its own place (world z), rotated z-up → Y-up.
        let offset = Vec3::new(0.0, 0.0, -(i as f32) * SPACING);
        let mut spec = TeleopRigSpec::default_rig().expect("the embedded rig loads");
        spec.transform = Transform::from_translation(offset).with_rotation(rig_to_world());
        let rig = spawn_teleop_rig(&mut commands, &spec).expect("rig spawns");
        // The wall 10 to 45 mm ahead of the slave (mid-stroke 0.1375 m); the hand ramps to 0.2 m.
        let x_wall = 0.1375 + 0.01 + 0.005 * i as f32;
        commands.entity(rig).insert((
            FleetIndex(i),
            ScriptedOperator {
                drive: Drive::HandPosition,
                profile: Profile::Ramp {
                    from: None,
                    to: 0.2,
                    start: 0.2,
                    duration: 2.0,
                },
                disturbance: None,
            },
        ));
        let face = SLAVE_BARREL_X + x_wall + EE_FRONT;
        let centre = Vec3::new(face + 0.05, SLAVE_YZ.0, SLAVE_YZ.1);
        commands.spawn((
            RigidBody::Fixed,
            Collider::cuboid(0.05, 0.1, 0.1),
            Transform::from_translation(offset + rig_to_world() * centre)
                .with_rotation(rig_to_world()),
            Mesh3d(wall_mesh.clone()),
            MeshMaterial3d(wall_material.clone()),
        ));
    }
    let focus = Vec3::new(0.0, 0.3, -(N as f32 - 1.0) * SPACING * 0.5);
    commands.spawn((
        Camera3d::default(),
        Transform::from_translation(focus + Vec3::new(4.2, 2.6, 2.4)).looking_at(focus, Vec3::Y),
    ));
    window::spawn_light_and_hud(&mut commands);
}

fn hud(
    rigs: Query<(&FleetIndex, &TeleopReadout)>,
    mut text: Query<&mut Text, With<window::HudText>>,
) {
    let mut rows: Vec<_> = rigs.iter().collect();
    rows.sort_by_key(|(i, _)| i.0);
    let t = rows.first().map_or(0.0, |(_, r)| r.time);
    let mut s = format!(
        "{N} rigs (5 m lines), each its own 1 kHz loop in a 64 Hz world   t = {t:.2} s\n\
         rig  wall [mm]  hand [mm]   felt [N]  contact [N]\n"
    );
    for (i, r) in rows {
        let wall = (0.01 + 0.005 * i.0 as f64) * 1e3;
        s += &format!(
            " {:>2}   +{:>5.1}    {:>7.1}   {:>7.2}   {:>7.2}{}\n",
            i.0,
            wall,
            r.x_hand * 1e3,
            r.felt_force,
            r.contact_force,
            if r.in_contact_above(CONTACT_DISPLAY_THRESHOLD_N) {
                "  CONTACT"
            } else {
                ""
            }
        );
    }
    for mut t in &mut text {
        t.0 = s.clone();
    }
}
