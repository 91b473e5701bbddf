//! Interactive pneumatic teleoperation in a Bevy window: the paper's 5 m master/slave rig
//! (Elmasry & Liermann, FPMC2013) spawned beside bevy_rapier3d by `PneumaticTeleopPlugin`,
//! with an obstacle course in the slave's lane — a rigid wall, a box that slides on a table
//! with friction and a spring-mounted soft plate — which are ordinary bevy_rapier colliders.
//! You move the operator's hand; the slave follows through 5 m of air, and when it touches an
//! obstacle the HUD and the arrows show what the operator feels (yellow, at the master handle)
//! next to the contact force (magenta, at the slave's end effector). Chambers and lines are
//! coloured by pressure (blue = exhaust, red = supply).
//!
//! Run: `cargo run --features bevy_render --example bevy_teleop`
//!
//! Controls: drag with the left mouse button (left/right) or hold ←/→ (A/D; Shift: faster) to
//! move the hand; Space releases/grips the handle; 1 wall, 2 box, 3 soft plate, 0 no obstacle;
//! right mouse drag orbits the camera, the wheel zooms.
//!
//! `--screenshot PATH --frames N`: scripted hand (ramp into the wall, as
//! `assets/scenarios/wall_5m.toml`), a fixed 1/60 s of simulated time per frame, a PNG of frame
//! N saved through Bevy's screenshot API, then exit. `scripts/screenshot.sh` runs this under
//! `xvfb-run`.

#[path = "shared/window.rs"]
mod window;

use bevy::input::mouse::{AccumulatedMouseMotion, AccumulatedMouseScroll};
use bevy::prelude::*;
use bevy::time::TimeUpdateStrategy;
use bevy_rapier3d::prelude::*;
use pneumatic_teleop::bevy_plugin::visuals::{
    PneumaticTeleopVisualsPlugin, CONTACT_COLOUR, FELT_COLOUR,
};
use pneumatic_teleop::bevy_plugin::{
    spawn_teleop_rig, Controllers, OperatorInput, PneumaticTeleopPlugin, ScriptedOperator,
    TeleopReadout, TeleopRig, TeleopRigSpec, CONTACT_DISPLAY_THRESHOLD_N,
};
use pneumatic_teleop::scenario::config::{Drive, Profile};
use std::f32::consts::FRAC_PI_2;
use std::time::Duration;

/// Slave end-effector front face in world x [m] at slave coordinate `q` (urdf/teleop_5m.urdf:
/// barrel at x = −0.3375, face 0.43 m along the rod).
fn ee_face(q: f32) -> f32 {
    q + 0.0925
}
/// The slave lane in the Y-up world: the rig's (y, z) = (−0.25, 0.3) rotated to Y-up.
const LANE: Vec3 = Vec3::new(0.0, 0.3, 0.25);
/// Where each obstacle's front face sits when selected, in slave coordinates [m].
/// (The slave starts at mid-stroke, 0.1375 m; its stroke ends at 0.275 m.)
const WALL_AT: f32 = 0.16;
const BOX_AT: f32 = 0.15;
const PLATE_AT: f32 = 0.15;

#[derive(Clone, Copy, PartialEq, Eq, Debug)]
enum Kind {
    Wall,
    Crate,
    Plate,
}

/// An obstacle (or part of one): where it works and where it is parked (out of reach).
#[derive(Component)]
struct Obstacle {
    kind: Kind,
    work: Vec3,
    park: Vec3,
}

#[derive(Resource)]
struct Selected(Option<Kind>);

#[derive(Resource)]
struct Hand {
    x: f64,
    v: f64,
    gripping: bool,
}

#[derive(Resource)]
struct Orbit {
    focus: Vec3,
    radius: f32,
    yaw: f32,
    pitch: f32,
}

#[derive(Component)]
struct Bar(bool);

fn main() {
    let shot = window::shot_plan(180);

    let mut app = App::new();
    app.add_plugins(window::window_plugins("pneumatic_teleop — Bevy"))
        .add_plugins(RapierPhysicsPlugin::<NoUserData>::default().in_fixed_schedule())
        .add_plugins(PneumaticTeleopPlugin::default())
        .add_plugins(PneumaticTeleopVisualsPlugin::default())
        .insert_resource(ClearColor(Color::srgb(0.08, 0.09, 0.11)))
        .insert_resource(Selected(Some(Kind::Wall)))
        .insert_resource(Hand {
            x: 0.1375,
            v: 0.0,
            gripping: true,
        })
        .insert_resource(Orbit {
            focus: Vec3::new(0.22, 0.25, 0.05),
            radius: 1.6,
            yaw: -0.35,
            pitch: 0.55,
        })
        .add_systems(Startup, setup)
        .add_systems(Update, (select_obstacle, place_obstacles).chain())
        .add_systems(Update, (orbit_camera, hud));
    if let Some(plan) = shot {
        // Deterministic: 1/60 s of simulated time per rendered frame, scripted hand.
        app.insert_resource(TimeUpdateStrategy::ManualDuration(Duration::from_secs_f64(
            1.0 / 60.0,
        )))
        .insert_resource(plan)
        .add_systems(Update, window::screenshot);
    } else {
        app.add_systems(Update, drive_hand);
    }
    app.run();
}

#[expect(
    clippy::too_many_lines,
    reason = "an example's setup reads top to bottom: camera, light, rig, wall, HUD"
)]
fn setup(
    mut commands: Commands,
    mut meshes: ResMut<Assets<Mesh>>,
    mut materials: ResMut<Assets<StandardMaterial>>,
    shot: Option<Res<window::ShotPlan>>,
) {
    // The rig, z-up in its URDF, rotated into Bevy's Y-up world.
    let mut spec = TeleopRigSpec::default_rig().expect("embedded rig loads");
    spec.transform = Transform::from_rotation(Quat::from_rotation_x(-FRAC_PI_2));
    let rig = spawn_teleop_rig(&mut commands, &spec).expect("rig spawns");
    if shot.is_some() {
        commands.entity(rig).insert(ScriptedOperator {
            drive: Drive::HandPosition,
            profile: Profile::Ramp {
                from: None,
                to: 0.2,
                start: 0.2,
                duration: 1.0,
            },
            disturbance: None,
        });
    } else {
        commands.entity(rig).insert(OperatorInput::HandPosition {
            x_h: 0.1375,
            v_h: 0.0,
        });
    }

    let mat = |materials: &mut Assets<StandardMaterial>, c: Color| {
        materials.add(StandardMaterial {
            base_color: c,
            perceptual_roughness: 0.8,
            ..default()
        })
    };
    // Ground and table (the box slides on the table).
    commands.spawn((
        Mesh3d(meshes.add(Cuboid::new(3.0, 0.02, 2.0))),
        MeshMaterial3d(mat(&mut materials, Color::srgb(0.22, 0.23, 0.26))),
        Transform::from_xyz(0.3, -0.01, 0.0),
    ));
    let table_top = LANE.y - 0.05;
    commands.spawn((
        Mesh3d(meshes.add(Cuboid::new(1.2, 0.02, 0.3))),
        MeshMaterial3d(mat(&mut materials, Color::srgb(0.45, 0.36, 0.26))),
        Transform::from_xyz(0.7, table_top - 0.01, LANE.z),
        RigidBody::Fixed,
        Collider::cuboid(0.6, 0.01, 0.15),
        Friction::coefficient(0.3),
    ));
    let park_x = |k: f32| 0.62 + 0.22 * k;
    // Wall: fixed.
    let wall_work = Vec3::new(ee_face(WALL_AT) + 0.02, LANE.y, LANE.z);
    commands.spawn((
        Obstacle {
            kind: Kind::Wall,
            work: wall_work,
            park: Vec3::new(park_x(0.0), LANE.y, LANE.z),
        },
        Mesh3d(meshes.add(Cuboid::new(0.04, 0.2, 0.25))),
        MeshMaterial3d(mat(&mut materials, Color::srgb(0.55, 0.55, 0.6))),
        Transform::from_translation(wall_work),
        RigidBody::Fixed,
        Collider::cuboid(0.02, 0.1, 0.125),
    ));
    // Box: dynamic, 0.5 kg, slides on the table (friction 0.3: about 1.5 N to push).
    let s = 0.08;
    let box_work = Vec3::new(ee_face(BOX_AT) + 0.5 * s, table_top + 0.5 * s, LANE.z);
    commands.spawn((
        Obstacle {
            kind: Kind::Crate,
            work: box_work,
            park: Vec3::new(park_x(1.0), table_top + 0.5 * s, LANE.z),
        },
        Mesh3d(meshes.add(Cuboid::new(s, s, s))),
        MeshMaterial3d(mat(&mut materials, Color::srgb(0.8, 0.6, 0.2))),
        Transform::from_translation(box_work),
        RigidBody::Dynamic,
        Collider::cuboid(0.5 * s, 0.5 * s, 0.5 * s),
        ColliderMassProperties::Mass(0.5),
        Friction::coefficient(0.3),
        Velocity::default(),
        Sleeping::disabled(),
    ));
    // Soft plate: 20 g plate on a 400 N/m spring along x, anchored to a fixed post.
    let plate_work = Vec3::new(ee_face(PLATE_AT) + 0.005, LANE.y, LANE.z);
    let plate_park = Vec3::new(park_x(2.0), LANE.y, LANE.z);
    let post_off = Vec3::new(0.12, 0.0, 0.0);
    let post = commands
        .spawn((
            Obstacle {
                kind: Kind::Plate,
                work: plate_work + post_off,
                park: plate_park + post_off,
            },
            Mesh3d(meshes.add(Cuboid::new(0.02, 0.16, 0.16))),
            MeshMaterial3d(mat(&mut materials, Color::srgb(0.3, 0.3, 0.35))),
            Transform::from_translation(plate_work + post_off),
            RigidBody::Fixed,
        ))
        .id();
    let joint = PrismaticJointBuilder::new(Vec3::X)
        .local_anchor1(-post_off)
        .limits([-0.02, 0.1])
        .motor_model(MotorModel::ForceBased)
        .motor_position(0.0, 400.0, 4.0)
        .motor_max_force(f32::MAX);
    commands.spawn((
        Obstacle {
            kind: Kind::Plate,
            work: plate_work,
            park: plate_park,
        },
        Mesh3d(meshes.add(Cuboid::new(0.01, 0.09, 0.09))),
        MeshMaterial3d(mat(&mut materials, Color::srgb(0.2, 0.75, 0.45))),
        Transform::from_translation(plate_work),
        RigidBody::Dynamic,
        Collider::cuboid(0.005, 0.045, 0.045),
        ColliderMassProperties::Mass(0.02),
        GravityScale(0.0),
        Velocity::default(),
        Sleeping::disabled(),
        ImpulseJoint::new(post, joint),
    ));

    commands.spawn((Camera3d::default(), Transform::default()));

    // HUD: text and two bars (felt vs contact force, 12 px per newton).
    window::spawn_light_and_hud(&mut commands);
    for (i, felt) in [true, false].into_iter().enumerate() {
        commands.spawn((
            Bar(felt),
            Node {
                position_type: PositionType::Absolute,
                bottom: Val::Px(40.0 - 22.0 * i as f32),
                left: Val::Px(150.0),
                height: Val::Px(16.0),
                width: Val::Px(0.0),
                ..default()
            },
            BackgroundColor(if felt { FELT_COLOUR } else { CONTACT_COLOUR }),
        ));
        commands.spawn((
            Text::new(if felt { "felt" } else { "contact" }),
            TextFont {
                font_size: FontSize::Px(15.0),
                ..default()
            },
            TextColor(if felt { FELT_COLOUR } else { CONTACT_COLOUR }),
            Node {
                position_type: PositionType::Absolute,
                bottom: Val::Px(38.0 - 22.0 * i as f32),
                left: Val::Px(12.0),
                ..default()
            },
        ));
    }
}

/// Keys 0–3 pick the obstacle in the slave's lane.
fn select_obstacle(keys: Res<ButtonInput<KeyCode>>, mut sel: ResMut<Selected>) {
    let pick = [
        (KeyCode::Digit0, None),
        (KeyCode::Digit1, Some(Kind::Wall)),
        (KeyCode::Digit2, Some(Kind::Crate)),
        (KeyCode::Digit3, Some(Kind::Plate)),
    ];
    for (k, s) in pick {
        if keys.just_pressed(k) {
            sel.0 = s;
        }
    }
}

/// Moves the selected obstacle into the lane and parks the others out of the slave's reach.
fn place_obstacles(
    sel: Res<Selected>,
    mut q: Query<(&Obstacle, &mut Transform, Option<&mut Velocity>)>,
) {
    if !sel.is_changed() {
        return;
    }
    for (o, mut t, v) in &mut q {
        t.translation = if sel.0 == Some(o.kind) {
            o.work
        } else {
            o.park
        };
        t.rotation = Quat::IDENTITY;
        if let Some(mut v) = v {
            *v = Velocity::zero();
        }
    }
}

/// Keyboard and mouse drive the hand target (master cylinder coordinate).
fn drive_hand(
    keys: Res<ButtonInput<KeyCode>>,
    buttons: Res<ButtonInput<MouseButton>>,
    motion: Res<AccumulatedMouseMotion>,
    time: Res<Time>,
    mut hand: ResMut<Hand>,
    mut rigs: Query<&mut OperatorInput, With<TeleopRig>>,
) {
    let dt = time.delta_secs_f64().max(1e-6);
    let fast = keys.pressed(KeyCode::ShiftLeft) || keys.pressed(KeyCode::ShiftRight);
    let speed = if fast { 0.15 } else { 0.05 }; // [m/s]
    let mut dx = 0.0;
    if keys.pressed(KeyCode::ArrowRight) || keys.pressed(KeyCode::KeyD) {
        dx += speed * dt;
    }
    if keys.pressed(KeyCode::ArrowLeft) || keys.pressed(KeyCode::KeyA) {
        dx -= speed * dt;
    }
    if buttons.pressed(MouseButton::Left) {
        dx += motion.delta.x as f64 * 4e-4; // 0.4 mm per pixel
    }
    if keys.just_pressed(KeyCode::Space) {
        hand.gripping = !hand.gripping;
    }
    let x = (hand.x + dx).clamp(-0.02, 0.30);
    hand.v = (x - hand.x) / dt;
    hand.x = x;
    for mut input in &mut rigs {
        *input = if hand.gripping {
            OperatorInput::HandPosition {
                x_h: hand.x,
                v_h: hand.v,
            }
        } else {
            OperatorInput::Released
        };
    }
}

fn orbit_camera(
    buttons: Res<ButtonInput<MouseButton>>,
    motion: Res<AccumulatedMouseMotion>,
    scroll: Res<AccumulatedMouseScroll>,
    mut orbit: ResMut<Orbit>,
    mut cam: Query<&mut Transform, With<Camera3d>>,
) {
    if buttons.pressed(MouseButton::Right) {
        orbit.yaw -= motion.delta.x * 0.005;
        orbit.pitch = (orbit.pitch + motion.delta.y * 0.005).clamp(-0.2, 1.5);
    }
    orbit.radius = (orbit.radius * (1.0 - 0.1 * scroll.delta.y)).clamp(0.3, 6.0);
    let dir = Vec3::new(
        orbit.yaw.sin() * orbit.pitch.cos(),
        orbit.pitch.sin(),
        orbit.yaw.cos() * orbit.pitch.cos(),
    );
    for mut t in &mut cam {
        *t = Transform::from_translation(orbit.focus + dir * orbit.radius)
            .looking_at(orbit.focus, Vec3::Y);
    }
}

fn hud(
    rigs: Query<(&TeleopRig, &TeleopReadout, &Controllers)>,
    sel: Res<Selected>,
    mut text: Query<&mut Text, With<window::HudText>>,
    mut bars: Query<(&Bar, &mut Node)>,
) {
    let Some((rig, r, ctrl)) = rigs.iter().next() else {
        return;
    };
    let ks = ctrl.0.first().map_or(f64::NAN, |c| c.ks);
    let bar = |p: f64| p / 1e5;
    let obstacle = match sel.0 {
        Some(Kind::Wall) => "rigid wall",
        Some(Kind::Crate) => "box on table (0.5 kg, mu 0.3)",
        Some(Kind::Plate) => "soft plate (400 N/m)",
        None => "none",
    };
    let s = format!(
        "Pneumatic teleoperation - {} ({} m lines), K_s = {:.2} N/mm, t = {:.2} s\n\
         felt force    {:>7.2} N   (yellow arrow, master handle)\n\
         contact force {:>7.2} N   (magenta arrow, slave){}\n\
         hand {:>6.1} mm   master {:>6.1} mm   slave {:>6.1} mm\n\
         master P1 {:.3}  P2 {:.3} bar   slave P1 {:.3}  P2 {:.3} bar (abs)\n\
         obstacle: {}\n\
         drag LMB or <-/-> : hand   Space: grip/release   1 wall 2 box 3 plate 0 none   RMB orbit, wheel zoom",
        rig.robot_name,
        5,
        ks / 1000.0,
        r.time,
        r.felt_force,
        r.contact_force,
        if r.in_contact_above(CONTACT_DISPLAY_THRESHOLD_N) {
            "   CONTACT"
        } else {
            ""
        },
        r.x_hand * 1e3,
        r.x_master * 1e3,
        r.x_slave * 1e3,
        bar(r.p_master_1),
        bar(r.p_master_2),
        bar(r.p_slave_1),
        bar(r.p_slave_2),
        obstacle,
    );
    for mut t in &mut text {
        t.0 = s.clone();
    }
    for (b, mut n) in &mut bars {
        let f = if b.0 { r.felt_force } else { r.contact_force };
        n.width = Val::Px((f.abs() as f32 * 12.0).min(1000.0));
    }
}
