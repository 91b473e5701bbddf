//! Two-axis pneumatic teleoperation in a Bevy window: the x-y gantry of `urdf/gantry_xy_5m.urdf`
//! (two of the paper's channels, the y cylinders carried on the x rods, 5 m lines) spawned by
//! `PneumaticTeleopPlugin`, with a frictionless wall at 45° in the tool's way — an ordinary
//! bevy_rapier half-space. Drag with the left mouse button to move the operator's handle in
//! the gantry's plane (drag = hand: right is +x, up is +y, both channels at once through
//! [`OperatorInput`] and [`ChannelInputs`]); when the tool meets the wall, the arrows show the
//! force the operator feels (yellow, at the master handle) and the contact force (magenta, at
//! the tool) as world vectors ([`TeleopForceVectors`]), and the HUD prints both and the vector
//! transparency `|F_felt − F_contact|/|F_contact|`. The world steps at Bevy's 64 Hz; the rig
//! runs its own 1 kHz loop inside each step (multirate stepping, `docs/bevy.md`).
//!
//! Run: `cargo run --features bevy_render --example bevy_gantry`
//!
//! Controls: left mouse drag moves the handle (0.1 mm per pixel); Space releases/grips it;
//! R returns it to the start.
//!
//! `--screenshot PATH --frames N`: scripted hand (20 mm along both axes into the wall, as
//! `assets/scenarios/multi_axis/gantry_wall45_5m.toml`), 1/60 s of simulated time per frame, a
//! PNG of frame N, then exit (run under `xvfb-run` as `scripts/screenshot.sh` does).

#[path = "shared/window.rs"]
mod window;

use bevy::input::mouse::AccumulatedMouseMotion;
use bevy::prelude::*;
use bevy::time::TimeUpdateStrategy;
use bevy_rapier3d::prelude::*;
use pneumatic_teleop::bevy_plugin::visuals::{
    PneumaticTeleopVisualsPlugin, CONTACT_COLOUR, FELT_COLOUR,
};
use pneumatic_teleop::bevy_plugin::{
    spawn_teleop_rig, ChannelInputs, OperatorInput, PneumaticTeleopPlugin, TeleopForceVectors,
    TeleopRig, TeleopRigSpec, TeleopRigState, END_EFFECTOR_GROUP,
};
use std::f32::consts::FRAC_PI_2;
use std::path::Path;
use std::time::Duration;

/// Both axes start at mid-stroke [m].
const MID: f64 = 0.1375;
/// The wall of `gantry_wall45_5m.toml` in the rig's z-up frame: a point and its normal.
const WALL_POINT: Vec3 = Vec3::new(0.315, 0.3275, 0.3);
const WALL_NORMAL: Vec3 = Vec3::new(-1.0, -1.0, 0.0);
/// Arrow length per newton [m/N].
const ARROW: f32 = 0.04;

/// The rig's z-up frame turned into Bevy's y-up world.
fn rig_to_world() -> Quat {
    Quat::from_rotation_x(-FRAC_PI_2)
}

/// The handle's displacement [m] along the x and y channels, and whether it is gripped.
#[derive(Resource)]
struct Hand {
    d: [f64; 2],
    v: [f64; 2],
    gripping: bool,
}

fn main() {
    let shot = window::shot_plan(240);
    let mut app = App::new();
    app.add_plugins(window::window_plugins("pneumatic_teleop — x-y gantry"))
        .add_plugins(RapierPhysicsPlugin::<NoUserData>::default().in_fixed_schedule())
        // The game's own 64 Hz: the rig runs its 1 kHz loop in a world of its own inside each
        // game step, with multibody joints (the carried y cylinder exact; docs/bevy.md).
        .add_plugins(PneumaticTeleopPlugin::default())
        .add_plugins(PneumaticTeleopVisualsPlugin::default())
        .insert_resource(ClearColor(Color::srgb(0.08, 0.09, 0.11)))
        .insert_resource(Hand {
            d: [0.0; 2],
            v: [0.0; 2],
            gripping: true,
        })
        .add_systems(Startup, setup)
        .add_systems(Update, (apply_hand, arrows, hud).chain());
    if let Some(plan) = shot {
        app.insert_resource(TimeUpdateStrategy::ManualDuration(Duration::from_secs_f64(
            1.0 / 60.0,
        )))
        .insert_resource(plan)
        .add_systems(Update, (script_hand.before(apply_hand), window::screenshot));
    } else {
        app.add_systems(Update, drag_hand.before(apply_hand));
    }
    app.run();
}

fn setup(
    mut commands: Commands,
    mut meshes: ResMut<Assets<Mesh>>,
    mut materials: ResMut<Assets<StandardMaterial>>,
) {
    let urdf = Path::new(env!("CARGO_MANIFEST_DIR")).join("urdf/gantry_xy_5m.urdf");
    let mut spec = TeleopRigSpec::from_file(&urdf).expect("the shipped gantry loads");
    spec.transform = Transform::from_rotation(rig_to_world());
    spawn_teleop_rig(&mut commands, &spec).expect("rig spawns");
    // The 45° wall: a half-space that only the tool touches, and a slab to see it by.
    let (p, n) = (
        rig_to_world() * WALL_POINT,
        rig_to_world() * WALL_NORMAL.normalize(),
    );
    commands.spawn((
        RigidBody::Fixed,
        Collider::halfspace(n).expect("non-zero normal"),
        CollisionGroups::new(Group::GROUP_3, END_EFFECTOR_GROUP),
        Transform::from_translation(p),
    ));
    commands.spawn((
        // Thin along the normal (the transform's −z looks along it), 25 cm along the wall.
        Mesh3d(meshes.add(Cuboid::new(0.25, 0.12, 0.004))),
        MeshMaterial3d(materials.add(StandardMaterial {
            base_color: Color::srgba(0.55, 0.6, 0.7, 0.6),
            alpha_mode: AlphaMode::Blend,
            ..default()
        })),
        Transform::from_translation(p - n * 0.002).looking_to(n, Vec3::Y),
    ));
    // Above the gantry's plane, looking down at an angle (rig +x to the right, +y up-screen):
    // the slave gantry at rig y = −0.25 m in front, the master at y = 1 m behind it.
    let focus = rig_to_world() * Vec3::new(0.2, 0.55, 0.3);
    commands.spawn((
        Camera3d::default(),
        Transform::from_translation(focus + Vec3::new(0.0, 2.0, 0.9)).looking_at(focus, Vec3::Y),
    ));
    window::spawn_light_and_hud(&mut commands);
}

/// Mouse drag and keys move the handle.
fn drag_hand(
    keys: Res<ButtonInput<KeyCode>>,
    buttons: Res<ButtonInput<MouseButton>>,
    motion: Res<AccumulatedMouseMotion>,
    time: Res<Time>,
    mut hand: ResMut<Hand>,
) {
    let dt = time.delta_secs_f64().max(1e-6);
    let mut d = hand.d;
    if buttons.pressed(MouseButton::Left) {
        d[0] += motion.delta.x as f64 * 1e-4;
        d[1] -= motion.delta.y as f64 * 1e-4;
    }
    if keys.just_pressed(KeyCode::KeyR) {
        d = [0.0; 2];
    }
    if keys.just_pressed(KeyCode::Space) {
        hand.gripping = !hand.gripping;
    }
    for (i, di) in d.iter_mut().enumerate() {
        *di = di.clamp(-0.12, 0.12);
        hand.v[i] = (*di - hand.d[i]) / dt;
    }
    hand.d = d;
}

/// Screenshot mode: both axes ramp 20 mm from 0.2 s over 2 s (gantry_wall45_5m.toml).
fn script_hand(rigs: Query<&TeleopRigState>, mut hand: ResMut<Hand>) {
    let t = rigs.iter().next().map_or(0.0, |r| r.time);
    let s = ((t - 0.2) / 2.0).clamp(0.0, 1.0);
    let v = if s > 0.0 && s < 1.0 { 0.01 } else { 0.0 };
    *hand = Hand {
        d: [0.02 * s; 2],
        v: [v; 2],
        gripping: true,
    };
}

/// The handle drives the x channel ([`OperatorInput`]) and the y channel ([`ChannelInputs`]).
fn apply_hand(hand: Res<Hand>, mut rigs: Query<(&mut OperatorInput, &mut ChannelInputs)>) {
    let input = |i: usize| {
        if hand.gripping {
            OperatorInput::HandPosition {
                x_h: MID + hand.d[i],
                v_h: hand.v[i],
            }
        } else {
            OperatorInput::Released
        }
    };
    for (mut x, mut others) in &mut rigs {
        *x = input(0);
        if let Some(y) = others.get_mut("y") {
            *y = input(1);
        }
    }
}

/// The felt force at the master handle, the contact force at the tool (each rod's tip: 0.4 m
/// along the y rod's link frame, urdf/gantry_xy_5m.urdf).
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
    rigs: Query<(&TeleopForceVectors, Option<&TeleopRigState>)>,
    hand: Res<Hand>,
    mut text: Query<&mut Text, With<window::HudText>>,
) {
    let Some((v, state)) = rigs.iter().next() else {
        return;
    };
    // World vectors back in the rig's frame (x, y in the gantry's plane).
    let back = rig_to_world().inverse();
    let (f, c) = (back * v.felt, back * v.contact);
    let s = format!(
        "x-y gantry, 5 m lines, frictionless wall at 45 deg   t = {:.2} s\n\
         felt force    ({:>6.2}, {:>6.2}) N   |F| {:>5.2} N   (yellow, master handle)\n\
         contact force ({:>6.2}, {:>6.2}) N   |F| {:>5.2} N   (magenta, tool)\n\
         vector transparency {}\n\
         handle ({:>6.1}, {:>6.1}) mm from the start{}\n\
         drag LMB: handle   Space: grip/release   R: back to the start",
        state.map_or(0.0, |s| s.time),
        f.x,
        f.y,
        f.length(),
        c.x,
        c.y,
        c.length(),
        if v.transparency_error.is_finite() {
            format!("{:.2} %", 100.0 * v.transparency_error)
        } else {
            "n/a (no contact)".into()
        },
        hand.d[0] * 1e3,
        hand.d[1] * 1e3,
        if hand.gripping { "" } else { "   RELEASED" },
    );
    for mut t in &mut text {
        t.0 = s.clone();
    }
}
