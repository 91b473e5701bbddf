//! A dynamic box pushed by the x-y gantry in a Bevy world at the game's own 64 Hz: the box
//! (0.3 kg, turned 45°, on a floor with μ = 0.4) is an ordinary bevy_rapier body, the gantry's
//! 1 kHz loop runs in a world of its own inside each game step, and the momentum its tool gives
//! the box goes back to the game's body (multirate stepping, `docs/bevy.md`). Drag with the left
//! mouse button, or use the arrow keys or a gamepad's left stick (`TeleopInputPlugin` with
//! `TeleopInputMap::gantry_xy()`), to move the handle in the gantry's plane; the HUD shows the
//! felt and contact force vectors and flags contact above 0.1 N.
//!
//! Run: `cargo run --features bevy_render --example bevy_box_push`
//!
//! `--screenshot PATH --frames N`: the hand path of
//! `assets/scenarios/multi_axis/gantry_box_diagonal_5m.toml` (30 mm along both axes over 6 s),
//! 1/60 s of simulated time per frame, a PNG of frame N, then exit (`scripts/gallery.sh`).

#[path = "shared/window.rs"]
mod window;

use bevy::prelude::*;
use bevy::time::TimeUpdateStrategy;
use bevy_rapier3d::prelude::*;
use pneumatic_teleop::bevy_plugin::visuals::{
    PneumaticTeleopVisualsPlugin, CONTACT_COLOUR, FELT_COLOUR,
};
use pneumatic_teleop::bevy_plugin::{
    spawn_teleop_rig, ScriptedChannels, ScriptedOperator, TeleopForceVectors, TeleopInputMap,
    TeleopInputPlugin, TeleopReadout, TeleopRig, TeleopRigSpec, TeleopRigState,
    CONTACT_DISPLAY_THRESHOLD_N, END_EFFECTOR_GROUP,
};
use pneumatic_teleop::scenario::config::{Drive, OperatorConfig, Profile};
use std::f32::consts::{FRAC_PI_2, FRAC_PI_4};
use std::path::Path;
use std::time::Duration;

/// The box of `gantry_box_diagonal_5m.toml` in the rig's z-up frame: centre, half extents.
const BOX_CENTRE: Vec3 = Vec3::new(0.347_426_4, 0.359_926_4, 0.3);
const BOX_HALF: Vec3 = Vec3::new(0.05, 0.1, 0.05);
/// Arrow length per newton [m/N].
const ARROW: f32 = 0.04;

fn rig_to_world() -> Quat {
    Quat::from_rotation_x(-FRAC_PI_2)
}

fn main() {
    let shot = window::shot_plan(300);
    let mut app = App::new();
    app.add_plugins(window::window_plugins(
        "pneumatic_teleop — gantry pushing a box",
    ))
    .add_plugins(RapierPhysicsPlugin::<NoUserData>::default().in_fixed_schedule())
    .add_plugins(pneumatic_teleop::bevy_plugin::PneumaticTeleopPlugin::default())
    .add_plugins(PneumaticTeleopVisualsPlugin::default())
    .insert_resource(ClearColor(Color::srgb(0.08, 0.09, 0.11)))
    .add_systems(Startup, setup)
    .add_systems(Update, (arrows, hud));
    if let Some(plan) = shot {
        app.insert_resource(TimeUpdateStrategy::ManualDuration(Duration::from_secs_f64(
            1.0 / 60.0,
        )))
        .insert_resource(plan)
        .add_systems(Startup, script.after(setup))
        .add_systems(Update, window::screenshot);
    } else {
        app.add_plugins(TeleopInputPlugin)
            .insert_resource(TeleopInputMap::gantry_xy());
    }
    app.run();
}

#[derive(Component)]
struct Crate;

fn setup(
    mut commands: Commands,
    mut meshes: ResMut<Assets<Mesh>>,
    mut materials: ResMut<Assets<StandardMaterial>>,
) {
    let urdf = Path::new(env!("CARGO_MANIFEST_DIR")).join("urdf/gantry_xy_5m.urdf");
    let mut spec = TeleopRigSpec::from_file(&urdf).expect("the shipped gantry loads");
    spec.transform = Transform::from_rotation(rig_to_world());
    spawn_teleop_rig(&mut commands, &spec).expect("rig spawns");
    // Groups: the box touches the tool and the floor; the floor only the box.
    let (g_box, g_floor) = (Group::GROUP_3, Group::GROUP_4);
    let r = rig_to_world();
    let rot = r * Quat::from_rotation_z(FRAC_PI_4);
    commands.spawn((
        Crate,
        RigidBody::Dynamic,
        Collider::cuboid(BOX_HALF.x, BOX_HALF.y, BOX_HALF.z),
        ColliderMassProperties::Mass(0.3),
        Friction::coefficient(0.4),
        CollisionGroups::new(g_box, END_EFFECTOR_GROUP | g_floor),
        Transform::from_translation(r * BOX_CENTRE).with_rotation(rot),
        Mesh3d(meshes.add(Cuboid::new(
            2.0 * BOX_HALF.x,
            2.0 * BOX_HALF.y,
            2.0 * BOX_HALF.z,
        ))),
        MeshMaterial3d(materials.add(Color::srgb(0.75, 0.55, 0.3))),
    ));
    let floor_top = BOX_CENTRE.z - BOX_HALF.z;
    commands.spawn((
        RigidBody::Fixed,
        Collider::cuboid(1.0, 1.0, 0.02),
        Friction::coefficient(0.4),
        CollisionGroups::new(g_floor, g_box),
        Transform::from_translation(r * Vec3::new(0.3, 0.3, floor_top - 0.02)).with_rotation(r),
        Mesh3d(meshes.add(Cuboid::new(2.0, 2.0, 0.04))),
        MeshMaterial3d(materials.add(Color::srgba(0.5, 0.55, 0.6, 0.5))),
    ));
    let focus = r * Vec3::new(0.25, 0.45, 0.3);
    commands.spawn((
        Camera3d::default(),
        Transform::from_translation(focus + Vec3::new(0.0, 1.6, 0.8)).looking_at(focus, Vec3::Y),
    ));
    window::spawn_light_and_hud(&mut commands);
}

/// Screenshot mode: the scenario's hand path on both channels, evaluated at every rig step.
fn script(mut commands: Commands, rigs: Query<Entity, With<TeleopRig>>) {
    let ramp = || Profile::Ramp {
        from: None,
        to: 0.1375 + 0.03,
        start: 0.5,
        duration: 6.0,
    };
    for rig in &rigs {
        commands.entity(rig).insert((
            ScriptedOperator {
                drive: Drive::HandPosition,
                profile: ramp(),
                disturbance: None,
            },
            ScriptedChannels(vec![(
                "y".into(),
                OperatorConfig {
                    drive: Drive::HandPosition,
                    profile: ramp(),
                    disturbance: None,
                },
            )]),
        ));
    }
}

/// Felt force at the master handle, contact force at the tool.
fn arrows(
    rigs: Query<(&TeleopRig, &TeleopForceVectors)>,
    places: Query<&GlobalTransform>,
    mut gizmos: Gizmos,
) {
    for (rig, v) in &rigs {
        let tip = |name: &str| {
            rig.link(name)
                .and_then(|e| places.get(e).ok())
                .map(|t| t.transform_point(Vec3::new(0.4, 0.0, 0.0)))
        };
        if let Some(p) = tip("master_y_rod") {
            gizmos.arrow(p, p + v.felt * ARROW, FELT_COLOUR);
        }
        if let Some(p) = tip("slave_y_rod") {
            gizmos.arrow(p, p + v.contact * ARROW, CONTACT_COLOUR);
        }
    }
}

fn hud(
    rigs: Query<(&TeleopForceVectors, &TeleopReadout, Option<&TeleopRigState>)>,
    crates: Query<&Transform, With<Crate>>,
    mut text: Query<&mut Text, With<window::HudText>>,
) {
    let Some((v, r, state)) = rigs.iter().next() else {
        return;
    };
    let back = rig_to_world().inverse();
    let (f, c) = (back * v.felt, back * v.contact);
    let moved = crates
        .iter()
        .next()
        .map_or(Vec3::ZERO, |t| back * t.translation - BOX_CENTRE);
    let s = format!(
        "x-y gantry (5 m lines) pushing a 0.3 kg box, mu 0.4   t = {:.2} s   64 Hz world, 1 kHz rig\n\
         felt force    ({:>6.2}, {:>6.2}) N   (yellow, master handle)\n\
         contact force ({:>6.2}, {:>6.2}) N   (magenta, tool){}\n\
         box moved ({:>5.1}, {:>5.1}) mm   (mu m g = {:.2} N)\n\
         drag LMB, arrows or left stick: handle   Space: grip/release   R: back to the start",
        state.map_or(0.0, |s| s.time),
        f.x,
        f.y,
        c.x,
        c.y,
        if r.in_contact_above(CONTACT_DISPLAY_THRESHOLD_N) || c.length() as f64 > CONTACT_DISPLAY_THRESHOLD_N {
            "   CONTACT"
        } else {
            ""
        },
        moved.x * 1e3,
        moved.y * 1e3,
        0.4 * 0.3 * 9.81,
    );
    for mut t in &mut text {
        t.0 = s.clone();
    }
}
