//! The Bevy plugin in a headless Bevy app (`MinimalPlugins` + `TransformPlugin` + bevy_rapier in
//! the fixed schedule, stepped by hand with `TimeUpdateStrategy::ManualDuration` of one fixed
//! period per `app.update()`): held-slave stiffness, wall transparency against the headless
//! runner, contact with a collider spawned as ordinary game code, the schedule's ambiguities,
//! and the clearing of bevy_rapier's contact-force messages.
#![cfg(feature = "bevy")]

use bevy::ecs::message::Messages;
use bevy::ecs::schedule::{LogLevel, ScheduleBuildSettings};
use bevy::prelude::*;
use bevy::time::TimeUpdateStrategy;
use bevy_rapier3d::prelude::*;
use pneumatic_teleop::bevy_plugin::{
    spawn_teleop_rig, Cylinders, OperatorInput, PneumaticTeleopPlugin, RigStepping,
    ScriptedOperator, TeleopReadout, TeleopRigSpec, TeleopRigState,
};
use pneumatic_teleop::scenario::{self, Scenario};
use std::path::Path;
use std::time::Duration;

/// Fixed step [s] of these tests and of the shipped scenarios.
const DT: f64 = 0.001;
/// Slave barrel frame (chamber-1 end of the bore) in world x [m] (urdf/teleop_5m.urdf).
const SLAVE_BARREL_X: f32 = -0.3375;
/// End-effector front face in the rod frame [m]; its back face is 0.03 m behind.
const EE_FRONT: f32 = 0.43;
/// Slave axis lateral position (y, z) [m].
const SLAVE_YZ: (f32, f32) = (-0.25, 0.3);

fn scenario(name: &str) -> Scenario {
    let p = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("assets/scenarios")
        .join(name);
    Scenario::from_file(&p).expect("shipped scenario loads")
}

/// A headless app; `teleop_first` adds the plugin before `RapierPhysicsPlugin`.
fn app(teleop_first: bool) -> App {
    app_with(teleop_first, PneumaticTeleopPlugin::with_rate(1.0 / DT), DT)
}

/// A headless app with `teleop`, one fixed step of `dt` [s] per update.
fn app_with(teleop_first: bool, teleop: PneumaticTeleopPlugin, dt: f64) -> App {
    let mut app = App::new();
    app.add_plugins((MinimalPlugins, TransformPlugin));
    // The runner's world: gravity −z (the rig is z-up), default integration parameters.
    let rapier = RapierPhysicsPlugin::<NoUserData>::default()
        .in_fixed_schedule()
        .with_custom_initialization(
            RapierContextInitialization::InitializeDefaultRapierContext {
                integration_parameters: Default::default(),
                rapier_configuration: RapierConfiguration {
                    gravity: Vec3::new(0.0, 0.0, -9.81),
                    ..RapierConfiguration::new(1.0)
                },
            },
        );
    if teleop_first {
        app.add_plugins(teleop).add_plugins(rapier);
    } else {
        app.add_plugins(rapier).add_plugins(teleop);
    }
    app.insert_resource(TimeUpdateStrategy::ManualDuration(Duration::from_secs_f64(
        dt,
    )));
    app
}

fn spawn(app: &mut App, spec: &TeleopRigSpec, script: Option<ScriptedOperator>) -> Entity {
    let world = app.world_mut();
    let rig = {
        let mut commands = world.commands();
        spawn_teleop_rig(&mut commands, spec).expect("rig spawns")
    };
    world.flush();
    if let Some(s) = script {
        world.entity_mut(rig).insert(s);
    }
    rig
}

fn script_of(s: &Scenario) -> ScriptedOperator {
    ScriptedOperator {
        drive: s.config.operator.drive,
        profile: s.config.operator.profile.clone(),
        disturbance: s.config.operator.disturbance.clone(),
    }
}

/// A fixed wall as plain game code, its `+x` (or `−x`) face at world x `face` [m].
fn spawn_wall(app: &mut App, face: f32, facing_back: bool) -> Entity {
    let t = 0.05;
    let cx = if facing_back { face + t } else { face - t };
    app.world_mut()
        .spawn((
            RigidBody::Fixed,
            Collider::cuboid(t, 0.1, 0.1),
            Transform::from_xyz(cx, SLAVE_YZ.0, SLAVE_YZ.1),
        ))
        .id()
}

/// World x of the end effector's front face with the slave at cylinder coordinate `x` [m].
fn ee_face(x: f64) -> f32 {
    SLAVE_BARREL_X + x as f32 + EE_FRONT
}

/// Steps until the rig has taken `steps` fixed steps; returns the readout after each step.
fn run(app: &mut App, rig: Entity, steps: u64) -> Vec<TeleopReadout> {
    let mut out = Vec::with_capacity(steps as usize);
    let mut taken = 0;
    let mut updates = 0;
    while taken < steps {
        app.update();
        updates += 1;
        assert!(updates < steps + 10, "fixed steps stalled at {taken}");
        let Some(r) = app.world().get::<TeleopRigState>(rig) else {
            continue; // not bound yet
        };
        if r.steps > taken {
            assert_eq!(r.steps, taken + 1, "one fixed step per update");
            taken = r.steps;
            out.push(*app.world().get::<TeleopReadout>(rig).unwrap());
        }
    }
    out
}

/// Spawns the scenario's rig and its wall (a game collider) and runs `steps` fixed steps;
/// returns the readouts and the wall's slave coordinate [m].
fn wall_run(app: &mut App, s: &Scenario, steps: u64) -> (Vec<TeleopReadout>, f64) {
    let rig = spawn(app, &TeleopRigSpec::from_scenario(s), Some(script_of(s)));
    let wall_x = match &s.config.slave.obstacles[0] {
        pneumatic_teleop::scenario::config::Obstacle::Wall(wall) => wall.position,
        o => panic!("unexpected obstacle {o:?}"),
    };
    spawn_wall(app, ee_face(wall_x), true);
    (run(app, rig, steps), wall_x)
}

/// Mean of `f` over the last 10 % of `rows` (the runner's steady-state window).
fn steady(rows: &[TeleopReadout], f: impl Fn(&TeleopReadout) -> f64) -> f64 {
    let n = (rows.len() / 10).max(1);
    rows[rows.len() - n..].iter().map(f).sum::<f64>() / n as f64
}

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs()
}

/// (a) Slave held at mid-stroke between two fixed walls (game colliders), 10 N ramp on the
/// master rod (assets/scenarios/held_ramp_5m.toml). In steady state the controller's outer loop
/// gives `F = K_s·(x_m − x_s)`: the held stiffness is `K_s` = 2.4 N/mm.
#[test]
fn held_slave_stiffness_is_ks() {
    let s = scenario("held_ramp_5m.toml");
    let mut app = app(true);
    let rig = spawn(
        &mut app,
        &TeleopRigSpec::from_scenario(&s),
        Some(script_of(&s)),
    );
    let x_s0 = 0.5 * 0.275; // mid-stroke
    spawn_wall(&mut app, ee_face(x_s0), true);
    spawn_wall(&mut app, ee_face(x_s0) - 0.03, false);
    let steps = (s.config.duration / DT).round() as u64;
    let rows = run(&mut app, rig, steps);
    let f = steady(&rows, |r| r.felt_force);
    let dx = steady(&rows, |r| r.x_master - r.x_slave);
    let k = f / dx;
    let ks = s.circuit.controllers[0].ks.value;
    assert!((ks - 2400.0).abs() < 1e-9, "scenario uses the paper's K_s");
    // The rod force is the prescribed 10 N after the ramp; exact up to f64 rounding.
    assert!((f - 10.0).abs() < 1e-9, "rod force {f}");
    // 1 %: the closed loop's steady state is exactly F = K_s·Δx only if the inner pressure loop
    // settles without error; the spools centre (no flow into the held, closed volumes) so its
    // residual is set by the integrator's time constant at t = 4 s (the headless runner gives
    // 2.400 N/mm).
    assert!(rel(k, ks) < 0.01, "held stiffness {k} N/m vs K_s {ks} N/m");
    // The slave stays between the walls, within Rapier's default allowed penetration (1 mm).
    let xs = steady(&rows, |r| r.x_slave);
    assert!((xs - x_s0).abs() < 1e-3, "slave held at {xs} m");
    // The same bracket as the headless runner: same stiffness within 1 %.
    let head = scenario::run(&s, |_| {}).unwrap();
    let hk = head.summary.steady_stiffness_n_per_m.unwrap();
    assert!(rel(k, hk) < 0.01, "bevy {k} N/m vs headless {hk} N/m");
}

/// (b) Wall transparency (assets/scenarios/wall_5m.toml): the hand ramps 62.5 mm, the slave
/// meets a fixed wall (game collider) 22.5 mm ahead of mid-stroke. In steady contact there is no
/// flow and the spools are centred, so the same pressure difference acts on both pistons: the
/// operator feels exactly what the wall pushes back with.
#[test]
fn wall_transparency_matches_contact_and_headless_runner() {
    let s = scenario("wall_5m.toml");
    let mut app = app(false);
    let (rows, wall_x) = wall_run(&mut app, &s, (s.config.duration / DT).round() as u64);
    let felt = steady(&rows, |r| r.felt_force);
    let contact = steady(&rows, |r| r.contact_force);
    assert!(rows.last().unwrap().in_contact);
    // 1 %: felt = contact in steady contact (above); the reading's only corrections are the
    // solver-iteration bias (corrected exactly, see coupling/contact.rs) and f32 positions.
    assert!(
        rel(felt, contact) < 0.01,
        "felt {felt} N vs contact {contact} N"
    );
    // Against the headless runner on the same scenario: both drive the same PneumaticSystem
    // around the same Rapier step, so they agree to rounding; 1 % as the task's bound.
    let head = scenario::run(&s, |_| {}).unwrap();
    let hf = head.summary.steady.f_hand_n;
    let hc = head.summary.steady.f_contact_n;
    assert!(
        rel(felt, hf) < 0.01,
        "bevy felt {felt} N vs headless {hf} N"
    );
    assert!(
        rel(contact, hc) < 0.01,
        "bevy contact {contact} N vs headless {hc} N"
    );
    // And the value is the series stiffness of hand and closed loop:
    // F = k_h·K_s/(k_h + K_s)·(x_h − x_wall) = 16.55 N; 2 %: the inner loop's finite gain and
    // the gas spring's contribution shift it by 0.4 % in the headless runs.
    let (kh, ks) = (s.hand.stiffness.value, s.circuit.controllers[0].ks.value);
    let series = kh * ks / (kh + ks) * (0.2 - wall_x);
    assert!(
        rel(felt, series) < 0.02,
        "felt {felt} N vs series {series} N"
    );
}

/// (c) A collider spawned by game code (plain `Collider` + `RigidBody::Fixed`, default
/// collision groups) stops the slave: a contact is reported, bevy_rapier emits contact-force
/// messages naming the game's entity, and the felt force rises from the free-motion value to
/// the contact force.
#[test]
fn game_collider_is_felt() {
    // The rig in the game's world (its contact-force messages name the game's collider).
    let mut spec = TeleopRigSpec::default_rig().unwrap();
    spec.stepping = RigStepping::GameStep;
    let x_box = 0.17; // slave coordinate where its face meets the box [m]
    let x_h = 0.2; // hand target [m]
    let script = ScriptedOperator {
        drive: pneumatic_teleop::scenario::config::Drive::HandPosition,
        profile: pneumatic_teleop::scenario::config::Profile::Ramp {
            from: None,
            to: x_h,
            start: 0.1,
            duration: 1.0,
        },
        disturbance: None,
    };
    // Free run (no box) for the comparison value.
    let mut free = app(true);
    let rig_free = spawn(&mut free, &spec, Some(script.clone()));
    let free_rows = run(&mut free, rig_free, 3000);
    let felt_free = steady(&free_rows, |r| r.felt_force);

    let mut game = app(true);
    let rig = spawn(&mut game, &spec, Some(script));
    let size = 0.05;
    let obstacle = game
        .world_mut()
        .spawn((
            RigidBody::Fixed,
            Collider::cuboid(size, size, size),
            Transform::from_xyz(ee_face(x_box) + size, SLAVE_YZ.0, SLAVE_YZ.1),
        ))
        .id();
    let rows = run(&mut game, rig, 3000);
    let last = rows.last().unwrap();
    assert!(last.in_contact, "slave touches the game's box");
    // The slave stops at the box face, within Rapier's default allowed penetration
    // (`IntegrationParameters::normalized_allowed_linear_error` = 1 mm at length unit 1 m).
    assert!(
        (last.x_slave - x_box).abs() < 1e-3,
        "slave at {} m",
        last.x_slave
    );
    assert!(
        free_rows.last().unwrap().x_slave > x_h - 0.005,
        "free slave follows"
    );
    let felt = steady(&rows, |r| r.felt_force);
    let contact = steady(&rows, |r| r.contact_force);
    // Expected from the series spring of hand and held stiffness:
    // F = k_h·K_s/(k_h + K_s)·(x_h − x_box) = 12.41 N; 2 % as in the wall test.
    let (kh, ks) = (500.0, 2400.0);
    let series = kh * ks / (kh + ks) * (x_h - x_box);
    assert!(rel(felt, series) < 0.02, "felt {felt} N vs {series} N");
    assert!(
        rel(felt, contact) < 0.01,
        "felt {felt} N vs contact {contact} N"
    );
    // Free motion: only friction and the spring of the moving air are felt (well under 1 N at
    // rest), so the contact raises the felt force by an order of magnitude.
    assert!(felt_free.abs() < 0.5, "free felt force {felt_free} N");
    assert!(felt > 10.0 * felt_free.abs().max(0.1));
    // The game sees the contact through bevy_rapier's own messages, naming its entity.
    let msgs = game.world().resource::<Messages<ContactForceEvent>>();
    let names_box = msgs
        .iter_current_update_messages()
        .any(|e| e.collider1 == obstacle || e.collider2 == obstacle);
    assert!(names_box, "contact-force message with the game's collider");
}

/// Builds the physics schedule (`FixedUpdate`) with Bevy's ambiguity detection at
/// `LogLevel::Error`: building fails on any pair of systems with conflicting access and no
/// order, bevy_rapier's and the plugin's alike.
fn build_with_ambiguity_errors(app: &mut App) -> Result<(), String> {
    app.edit_schedule(FixedUpdate, |s| {
        s.set_build_settings(ScheduleBuildSettings {
            ambiguity_detection: LogLevel::Error,
            ..Default::default()
        });
    });
    app.world_mut().schedule_scope(FixedUpdate, |world, s| {
        s.initialize(world)
            .map(|_| ())
            .map_err(|e| format!("{e:?}"))
    })
}

/// (d) The plugin's systems have no ambiguous order with any system of the physics schedule
/// (in either plugin order), and the check does fire on a deliberately unordered system that
/// writes what the plugin's post-step system writes. (Bevy's system names are only available
/// with its `debug` feature, so the check covers the whole schedule rather than filtering by
/// name; bevy_rapier's own systems are unambiguous too.)
#[test]
fn plugin_systems_are_unambiguous() {
    for teleop_first in [true, false] {
        let mut a = app(teleop_first);
        let r = build_with_ambiguity_errors(&mut a);
        assert!(r.is_ok(), "teleop_first = {teleop_first}: {r:?}");
    }
    fn rogue(mut q: Query<&mut TeleopReadout>) {
        for mut r in &mut q {
            r.felt_force = 0.0;
        }
    }
    let mut b = app(true);
    b.add_systems(FixedUpdate, rogue);
    let r = build_with_ambiguity_errors(&mut b);
    assert!(
        r.is_err(),
        "an unordered writer of TeleopReadout must be reported"
    );
}

/// bevy_rapier inserts `Messages<ContactForceEvent>` without registering it; the plugin
/// registers it in either plugin order, so the messages are cleared: with one contact message
/// per fixed step and one fixed step per frame, at most two frames' worth are kept.
#[test]
fn contact_force_messages_are_cleared_in_either_plugin_order() {
    for teleop_first in [true, false] {
        // bevy_rapier's contact-force messages come from the game's world: the rig in it.
        let mut spec = TeleopRigSpec::default_rig().unwrap();
        spec.stepping = RigStepping::GameStep;
        let mut app = app(teleop_first);
        let rig = spawn(&mut app, &spec, None);
        // A wall right at the slave's face and a constant push on the master.
        spawn_wall(&mut app, ee_face(0.1375), true);
        app.world_mut()
            .entity_mut(rig)
            .insert(OperatorInput::RodForce { force: 5.0 });
        let rows = run(&mut app, rig, 600);
        assert!(rows.last().unwrap().in_contact);
        let n = app.world().resource::<Messages<ContactForceEvent>>().len();
        assert!(
            (1..=2).contains(&n),
            "teleop_first = {teleop_first}: {n} messages kept after 600 steps"
        );
        // The state mirrors are filled.
        let cyl = app.world().get::<Cylinders>(rig).unwrap();
        assert_eq!(cyl.0.len(), 2);
    }
}

/// (f) At the game's own rate: the default plugin keeps Bevy's `Time<Fixed>` (64 Hz) and sets
/// bevy_rapier's fixed step to it. Steady states have no flow and centred spools, so the held
/// stiffness is `K_s` and the wall's felt force equals its contact force at that step too, each
/// within 1 % (issue 12's bound at 1/60 s); the readout's time advances by the game's period.
#[test]
fn default_plugin_runs_at_the_games_fixed_rate() {
    let dt = 1.0 / 64.0;
    let s = scenario("held_ramp_5m.toml");
    let mut app = app_with(true, PneumaticTeleopPlugin::default(), dt);
    let rig = spawn(
        &mut app,
        &TeleopRigSpec::from_scenario(&s),
        Some(script_of(&s)),
    );
    let x_s0 = 0.5 * 0.275;
    spawn_wall(&mut app, ee_face(x_s0), true);
    spawn_wall(&mut app, ee_face(x_s0) - 0.03, false);
    let steps = (s.config.duration / dt).round() as u64;
    let rows = run(&mut app, rig, steps);
    let t = rows.last().unwrap().time;
    assert!((t - steps as f64 * dt).abs() < 1e-9, "readout time {t} s");
    let k = steady(&rows, |r| r.felt_force) / steady(&rows, |r| r.x_master - r.x_slave);
    let ks = s.circuit.controllers[0].ks.value;
    assert!(
        rel(k, ks) < 0.01,
        "held stiffness at 64 Hz {k} N/m vs K_s {ks} N/m"
    );

    let s = scenario("wall_5m.toml");
    let mut app = app_with(false, PneumaticTeleopPlugin::default(), dt);
    let (rows, _) = wall_run(&mut app, &s, (8.0 / dt).round() as u64);
    let (felt, contact) = (
        steady(&rows, |r| r.felt_force),
        steady(&rows, |r| r.contact_force),
    );
    assert!(rows.last().unwrap().in_contact);
    assert!(
        rel(felt, contact) < 0.01,
        "64 Hz: felt {felt} N vs contact {contact} N"
    );
}

/// (g) A rig whose slave joint bevy_rapier created as a fixed joint (game code replaced it
/// before the first step) cannot carry the cylinder: the plugin inserts a typed
/// `TeleopBindError::Joint` naming the rig and the cylinder, never a running state, and keeps
/// stepping the world.
#[test]
fn a_joint_that_cannot_carry_its_cylinder_gives_a_typed_bind_error() {
    use bevy_rapier3d::prelude::{FixedJointBuilder, ImpulseJoint};
    use pneumatic_teleop::bevy_plugin::{TeleopBindError, TeleopRig};
    let s = scenario("wall_5m.toml");
    let mut app = app(true);
    let mut spec = TeleopRigSpec::from_scenario(&s);
    spec.stepping = RigStepping::GameStep;
    let rig = spawn(&mut app, &spec, None);
    let (slave_name, slave_rod) = {
        let r = app.world().get::<TeleopRig>(rig).unwrap();
        let c = &r.cylinders[r.channel.slave];
        (c.name.clone(), c.joint_entity)
    };
    let parent = app.world().get::<ImpulseJoint>(slave_rod).unwrap().parent;
    app.world_mut()
        .entity_mut(slave_rod)
        .insert(ImpulseJoint::new(parent, FixedJointBuilder::new()));
    for _ in 0..5 {
        app.update();
    }
    assert!(app.world().get::<TeleopRigState>(rig).is_none());
    match app.world().get::<TeleopBindError>(rig) {
        Some(TeleopBindError::Joint {
            robot, cylinder, ..
        }) => {
            assert_eq!(robot, "teleop_5m");
            assert_eq!(cylinder, &slave_name);
        }
        other => panic!("expected a joint bind error, got {other:?}"),
    }
}

/// Seal friction needs a second joint the plugin does not spawn into the game's world: with
/// `RigStepping::GameStep` the spawn refuses the rig with a typed error naming the cylinder and
/// attribute instead of simulating without it; the multirate rig's own world has it and binds.
#[test]
fn a_rig_with_seal_friction_is_refused_with_a_typed_error() {
    let mut spec = TeleopRigSpec::default_rig().unwrap();
    spec.circuit.cylinders[1].seal_friction.coulomb.value = 1.7;
    spec.circuit.cylinders[1].seal_friction.breakaway.value = 2.0;
    let mut app = app(true);
    let rig = spawn(&mut app, &spec, None);
    run(&mut app, rig, 5);
    spec.stepping = RigStepping::GameStep;
    let world = app.world_mut();
    let r = {
        let mut commands = world.commands();
        spawn_teleop_rig(&mut commands, &spec).map(|_| ())
    };
    match r {
        Err(e) => assert_eq!(
            (e.element(), e.name(), e.attribute()),
            (Some("cylinder"), Some("slave"), Some("coulomb_friction")),
            "{e}"
        ),
        Ok(()) => panic!("a rig with seal friction spawned"),
    }
}

/// A fixed physics rate too slow for the explicit hand coupling (25 Hz: 40 ms, above the 31 ms
/// stable step of the default hand on the 0.2 kg rod, `scenario::divergence::stable_step`)
/// gives a typed bind error instead of a diverging rig; 64 Hz binds.
#[test]
fn a_physics_step_above_the_stable_step_gives_a_typed_bind_error() {
    use pneumatic_teleop::bevy_plugin::TeleopBindError;
    let s = scenario("wall_5m.toml");
    let mut slow = app_with(true, PneumaticTeleopPlugin::with_rate(25.0), 0.04);
    let mut game_step = TeleopRigSpec::from_scenario(&s);
    game_step.stepping = RigStepping::GameStep;
    let rig = spawn(&mut slow, &game_step, None);
    for _ in 0..5 {
        slow.update();
    }
    assert!(slow.world().get::<TeleopRigState>(rig).is_none());
    match slow.world().get::<TeleopBindError>(rig) {
        Some(TeleopBindError::UnstableStep { dt, limit, .. }) => {
            assert!(
                (dt - 0.04).abs() < 1e-6 && *limit < 0.04 && *limit > 0.02,
                "{dt} {limit}"
            )
        }
        other => panic!("expected an unstable-step bind error, got {other:?}"),
    }
    let mut ok = app_with(true, PneumaticTeleopPlugin::with_rate(64.0), 1.0 / 64.0);
    let rig = spawn(&mut ok, &game_step, None);
    for _ in 0..5 {
        ok.update();
    }
    assert!(ok.world().get::<TeleopRigState>(rig).is_some());
    // Multirate stepping runs the rig at its own 1 ms inside the 40 ms game step: it binds.
    let mut multi = app_with(true, PneumaticTeleopPlugin::with_rate(25.0), 0.04);
    let rig = spawn(&mut multi, &TeleopRigSpec::from_scenario(&s), None);
    let rows = run(&mut multi, rig, 25);
    assert!(rows
        .iter()
        .all(|r| r.x_master.is_finite() && r.x_slave.is_finite()));
}

/// (f) Multi-axis: the x-y gantry against the frictionless 45° wall of
/// `multi_axis/gantry_wall45_5m.toml`, both channels driven — x through [`OperatorInput`] (its
/// script), y through [`ChannelInputs`] set by game code every step — with the wall spawned as a
/// game half-space. The plugin's per-channel readouts and world force vectors equal the
/// headless runner's on the same rig with impulse joints (the plugin's representation): felt
/// and contact per axis within 1 % (the runner's and the plugin's Rapier worlds differ only in
/// bevy_rapier's body bookkeeping; the 1-axis comparison above agrees to 1e-3), the felt vector
/// equal to the contact vector within 1 % (the figure).
#[test]
fn a_two_axis_gantry_is_driven_on_every_channel_and_reads_out_world_force_vectors() {
    use pneumatic_teleop::bevy_plugin::{ChannelInputs, ChannelReadouts, TeleopForceVectors};
    let mut s = scenario("multi_axis/gantry_wall45_5m.toml");
    s.config.joints = pneumatic_teleop::rig::build::JointMode::Impulse;
    let reference = scenario::run(&s, |_| {}).unwrap();
    assert!(reference.summary.bounded);
    let mut app = app(true);
    let rig = spawn(
        &mut app,
        &TeleopRigSpec::from_scenario(&s),
        Some(script_of(&s)),
    );
    let pneumatic_teleop::scenario::config::Obstacle::Plane(plane) =
        s.config.slave.obstacles[0].clone()
    else {
        panic!("the scenario's wall is a plane");
    };
    let (point, normal) = (plane.point, plane.normal);
    let n = Vec3::new(normal[0] as f32, normal[1] as f32, normal[2] as f32).normalize();
    app.world_mut().spawn((
        RigidBody::Fixed,
        Collider::halfspace(n).unwrap(),
        CollisionGroups::new(
            Group::GROUP_3,
            pneumatic_teleop::bevy_plugin::END_EFFECTOR_GROUP,
        ),
        Transform::from_xyz(point[0] as f32, point[1] as f32, point[2] as f32),
    ));
    let y_drive = s.config.drives["y"].profile.clone();
    let y0 = reference.channels[0].trace[0].x_master_m;
    let steps = (s.config.duration / DT).round() as u64;
    let (mut rows_x, mut rows_y, mut vectors) = (Vec::new(), Vec::new(), Vec::new());
    let mut updates = 0;
    while (rows_x.len() as u64) < steps {
        let t = app
            .world()
            .get::<TeleopRigState>(rig)
            .map_or(0.0, |r| r.time);
        let (x_h, v_h) = y_drive.eval(t, y0);
        *app.world_mut()
            .get_mut::<ChannelInputs>(rig)
            .unwrap()
            .get_mut("y")
            .unwrap() = OperatorInput::HandPosition { x_h, v_h };
        let before = app
            .world()
            .get::<TeleopRigState>(rig)
            .map_or(0, |r| r.steps);
        app.update();
        updates += 1;
        assert!(updates < steps + 10);
        let Some(r) = app.world().get::<TeleopRigState>(rig) else {
            continue;
        };
        if r.steps > before {
            rows_x.push(*app.world().get::<TeleopReadout>(rig).unwrap());
            let others = app.world().get::<ChannelReadouts>(rig).unwrap();
            assert_eq!(others.0.len(), 1);
            assert_eq!(others.0[0].channel, "y");
            rows_y.push(others.0[0].readout);
            vectors.push(*app.world().get::<TeleopForceVectors>(rig).unwrap());
        }
    }
    let tail = vectors.len() / 10;
    let mean = |f: &dyn Fn(usize) -> f64| {
        (vectors.len() - tail..vectors.len()).map(f).sum::<f64>() / tail as f64
    };
    for (name, rows, runner) in [
        ("x", &rows_x, &reference.summary.steady),
        ("y", &rows_y, &reference.channels[0].summary.steady),
    ] {
        let felt = steady(rows, |r| r.felt_force);
        let contact = steady(rows, |r| r.contact_force);
        assert!(
            rel(felt, runner.f_hand_n) < 0.01,
            "{name}: felt {felt} vs runner {}",
            runner.f_hand_n
        );
        assert!(
            rel(contact, runner.f_contact_n) < 0.01,
            "{name}: contact {contact} vs runner {}",
            runner.f_contact_n
        );
    }
    let felt = [0, 1, 2].map(|i| mean(&|k| vectors[k].felt[i] as f64));
    let contact = [0, 1, 2].map(|i| mean(&|k| vectors[k].contact[i] as f64));
    let diff = ((felt[0] - contact[0]).powi(2)
        + (felt[1] - contact[1]).powi(2)
        + (felt[2] - contact[2]).powi(2))
    .sqrt();
    let mag = (contact[0].powi(2) + contact[1].powi(2) + contact[2].powi(2)).sqrt();
    assert!(
        mag > 5.0 && diff <= 0.01 * mag,
        "felt {felt:?} vs contact {contact:?}"
    );
    // Along the wall's normal −(1, 1)/√2 (frictionless): the contact vector has equal x and y.
    assert!((contact[0] - contact[1]).abs() <= 0.01 * mag, "{contact:?}");
    let last = vectors.last().unwrap();
    assert!(last.transparency_error < 0.01, "{last:?}");
}

// ---------------------------------------------------------------------------------------------
// Multirate stepping at a game's 64 Hz (issue 24): the rig at its own step inside each game
// step, against the headless runner at 1 ms on the same scenarios.
// ---------------------------------------------------------------------------------------------

/// The game's fixed step [s]: Bevy's default 64 Hz.
const GAME_DT: f64 = 1.0 / 64.0;

/// A shipped scenario with some of its lines replaced (`(old, new)` pairs, each present).
fn scenario_edit(name: &str, edits: &[(&str, &str)]) -> Scenario {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("assets/scenarios")
        .join(name);
    let mut text = std::fs::read_to_string(&path).unwrap();
    for (old, new) in edits {
        assert!(text.contains(old), "{name} has no `{old}`");
        text = text.replace(old, new);
    }
    Scenario::from_str(&text, name, path.parent().unwrap()).expect("variant loads")
}

/// Every rig step's readout of a multirate rig over `frames` game steps at 64 Hz.
fn run_rig_steps(app: &mut App, rig: Entity, frames: u64) -> Vec<TeleopReadout> {
    use pneumatic_teleop::bevy_plugin::multirate::RigWorld;
    let mut out = Vec::new();
    let mut taken = 0;
    let mut updates = 0;
    while taken < frames {
        app.update();
        updates += 1;
        assert!(updates < frames + 10, "fixed steps stalled at {taken}");
        let Some(r) = app.world().get::<TeleopRigState>(rig) else {
            continue;
        };
        if r.steps > taken {
            assert_eq!(r.steps, taken + 1, "one game step per update");
            taken = r.steps;
            out.extend_from_slice(&app.world().get::<RigWorld>(rig).unwrap().rig_steps);
        }
    }
    out
}

/// The runner's trace value `f` at time `t` [s], linear between its 1 ms rows (the
/// interpolation error, `Δt²·ÿ/8`, is below 1e-5 of the amplitude for these drives).
fn at(
    trace: &[pneumatic_teleop::scenario::TraceRow],
    t: f64,
    f: impl Fn(&pneumatic_teleop::scenario::TraceRow) -> f64,
) -> f64 {
    let dt = trace[1].t_s - trace[0].t_s;
    let i = (((t - trace[0].t_s) / dt).floor() as usize).min(trace.len() - 2);
    let (a, b) = (&trace[i], &trace[i + 1]);
    let s = ((t - a.t_s) / (b.t_s - a.t_s)).clamp(0.0, 1.0);
    f(a) + s * (f(b) - f(a))
}

/// Largest deviation of the Bevy rig steps from the runner over the run, divided by the
/// runner's amplitude (half its peak-to-peak): docs/coupling.md's error figure.
fn max_error(
    rows: &[TeleopReadout],
    trace: &[pneumatic_teleop::scenario::TraceRow],
    bevy: impl Fn(&TeleopReadout) -> f64,
    runner: impl Fn(&pneumatic_teleop::scenario::TraceRow) -> f64 + Copy,
) -> f64 {
    let (lo, hi) = trace
        .iter()
        .map(runner)
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), v| {
            (l.min(v), h.max(v))
        });
    let amp = 0.5 * (hi - lo);
    let t_end = trace.last().unwrap().t_s;
    rows.iter()
        .filter(|r| r.time <= t_end)
        .map(|r| (bevy(r) - at(trace, r.time, runner)).abs())
        .fold(0.0, f64::max)
        / amp
}

/// A multirate rig of scenario `s` driven by its script in a 64 Hz headless app.
fn multirate_app(s: &Scenario) -> (App, Entity) {
    let mut app = app_with(true, PneumaticTeleopPlugin::default(), GAME_DT);
    let rig = spawn(
        &mut app,
        &TeleopRigSpec::from_scenario(s),
        Some(script_of(s)),
    );
    (app, rig)
}

/// Free-slave tracking at 64 Hz (5 mm / 2 Hz, 20 mm / 0.4 Hz hand positions; 3 N / 1.5 Hz hand
/// force): master and slave within 1 % of their amplitude of the runner at 1 ms, the felt force
/// within 3 % of its amplitude, the force-driven hand within 2 % (issue 24's bounds). Both sides
/// are the same coupling at 0.977 and 1 ms, each within 0.03–0.2 % of the reference ODE
/// (docs/coupling.md); what the bounds test is that the game's 64 Hz step adds nothing.
#[test]
fn multirate_tracking_at_64_hz_matches_the_runner_at_1_ms() {
    let cases = [
        (
            "5 mm 2 Hz",
            "profile = { kind = \"sine\", amplitude = 0.005, frequency = 2.0 }",
            "hand_position",
            0.01,
        ),
        (
            "20 mm 0.4 Hz",
            "profile = { kind = \"sine\", amplitude = 0.02, frequency = 0.4 }",
            "hand_position",
            0.01,
        ),
        (
            "3 N 1.5 Hz",
            "profile = { kind = \"sine\", amplitude = 3.0, frequency = 1.5 }",
            "hand_force",
            0.02,
        ),
    ];
    for (name, profile, drive, bound) in cases {
        let s = scenario_edit(
            "tracking_5m.toml",
            &[
                (
                    "profile = { kind = \"sine\", amplitude = 0.0125, frequency = 0.4 }",
                    profile,
                ),
                ("drive = \"hand_position\"", &format!("drive = \"{drive}\"")),
                ("duration = 10.0", "duration = 3.0"),
            ],
        );
        let reference = scenario::run(&s, |_| {}).unwrap();
        let (mut app, rig) = multirate_app(&s);
        let rows = run_rig_steps(&mut app, rig, (3.0 / GAME_DT) as u64);
        let tr = &reference.trace;
        let e_m = max_error(&rows, tr, |r| r.x_master, |r| r.x_master_m);
        let e_s = max_error(&rows, tr, |r| r.x_slave, |r| r.x_slave_m);
        let e_f = max_error(&rows, tr, |r| r.felt_force, |r| r.f_hand_n);
        println!("{name}: master {e_m:.2e}, slave {e_s:.2e}, felt {e_f:.2e}");
        assert!(
            e_m < bound && e_s < bound,
            "{name}: master {e_m}, slave {e_s}"
        );
        assert!(e_f < 0.03, "{name}: felt {e_f}");
    }
}

/// Wall (steady push) and held slave at 64 Hz: steady felt and contact forces within 1 % of the
/// runner at 1 ms; the wall impact's impulse within 3 % (issue 24 asked for the peak within
/// 10 %; the peak of an impact stopped within one or two steps is where its onset falls in the
/// step grid, see the bound below). The wall is a fixed game collider, so its proxy is the wall
/// itself.
#[test]
fn multirate_wall_held_and_impact_at_64_hz_match_the_runner() {
    for name in ["wall_5m.toml", "wall_impact_5m.toml", "held_ramp_5m.toml"] {
        let s = scenario(name);
        let reference = scenario::run(&s, |_| {}).unwrap();
        let (mut app, rig) = multirate_app(&s);
        match s.config.slave.obstacles.first() {
            Some(pneumatic_teleop::scenario::config::Obstacle::Wall(wall)) => {
                spawn_wall(&mut app, ee_face(wall.position), true);
            }
            _ => {
                let x_s0 = 0.5 * 0.275;
                spawn_wall(&mut app, ee_face(x_s0), true);
                spawn_wall(&mut app, ee_face(x_s0) - 0.03, false);
            }
        }
        let rows = run_rig_steps(&mut app, rig, (s.config.duration / GAME_DT).round() as u64);
        let tr = &reference.trace;
        let tail = |f: &dyn Fn(&TeleopReadout) -> f64| steady(&rows, f);
        let n = tr.len() / 10;
        let rtail = |f: &dyn Fn(&pneumatic_teleop::scenario::TraceRow) -> f64| {
            tr[tr.len() - n..].iter().map(f).sum::<f64>() / n as f64
        };
        if name == "wall_impact_5m.toml" {
            let peak = rows.iter().map(|r| r.contact_force).fold(0.0, f64::max);
            let peak_r = tr.iter().map(|r| r.f_contact_n).fold(0.0, f64::max);
            // The impact's impulse: the first three steps from each side's contact onset. The
            // slave is stopped within one or two steps, and how its momentum splits between them
            // depends on where the onset falls in the step grid (1/1024 s here, 1 ms in the
            // runner): the peak is that split (measured: 61.0 + 20.8 N here against 79.5 + 0.8 N
            // in the runner), the impulse is not. Bound 3 %: after the stop the force ramps with
            // the chamber pressure (≈ 0.55 N/ms), and the two grids place the window's start up
            // to one step (1 ms) apart on that ramp: ≤ 0.55 N/ms · 3 ms · 1 ms ≈ 1.7e-3 N·s, 2 %
            // of the ≈ 0.08 N·s impulse.
            let window = |f: &[f64], dt: f64| -> f64 {
                let on = f
                    .iter()
                    .position(|&v| v > 0.5)
                    .expect("the slave hits the wall");
                f[on..(on + 3).min(f.len())].iter().sum::<f64>() * dt
            };
            let f_bevy: Vec<f64> = rows.iter().map(|r| r.contact_force).collect();
            let f_run: Vec<f64> = tr.iter().map(|r| r.f_contact_n).collect();
            let (j, j_r) = (
                window(&f_bevy, rows[1].time - rows[0].time),
                window(&f_run, s.config.physics_step),
            );
            println!(
                "{name}: impact impulse {j:.5} N·s vs runner {j_r:.5} N·s (peaks {peak:.1} vs \
                 {peak_r:.1} N)"
            );
            assert!(rel(j, j_r) < 0.03, "{name}: impulse {j} vs {j_r} N·s");
            continue;
        }
        let (felt, felt_r) = (tail(&|r| r.felt_force), rtail(&|r| r.f_hand_n));
        let (x, x_r) = (
            tail(&|r| r.x_master - r.x_slave),
            rtail(&|r| r.x_master_m - r.x_slave_m),
        );
        println!("{name}: felt {felt} vs {felt_r} N, x_m − x_s {x} vs {x_r} m");
        assert!(rel(felt, felt_r) < 0.01, "{name}: felt {felt} vs {felt_r}");
        assert!(rel(x, x_r) < 0.01, "{name}: deflection {x} vs {x_r}");
        if name == "wall_5m.toml" {
            let (c, c_r) = (tail(&|r| r.contact_force), rtail(&|r| r.f_contact_n));
            assert!(rel(c, c_r) < 0.01, "{name}: contact {c} vs {c_r}");
        }
    }
}

/// A free dynamic box (0.5 kg, no gravity, no friction) hit by the slave in a 64 Hz world:
/// the momentum the game's body receives equals the time integral of the rig's contact force
/// (summed over every rig step) within 1 % (issue 24), and the momentum the proxies metered
/// (momentum conservation across the two worlds; bound 1e-4, f32 round-off). The contact force
/// is the metered one: the steady-load correction of Rapier's impulses reads this short impact
/// 5 % low (measured: 0.0181 against 0.0191 N·s).
#[test]
fn a_box_pushed_at_64_hz_receives_the_momentum_of_the_contact_force() {
    use pneumatic_teleop::bevy_plugin::multirate::RigWorld;
    let s = scenario_edit(
        "wall_5m.toml",
        &[
            ("mode = \"obstacles\"", "mode = \"free\""),
            ("obstacles = [{ kind = \"wall\", position = 0.16 }]", ""),
            ("duration = 5.0", "duration = 2.0"),
        ],
    );
    let (mut app, rig) = multirate_app(&s);
    let (m, half): (f32, f32) = (0.5, 0.04);
    let body = app
        .world_mut()
        .spawn((
            RigidBody::Dynamic,
            Collider::cuboid(half, half, half),
            ColliderMassProperties::Mass(m),
            Friction::coefficient(0.0),
            GravityScale(0.0),
            Velocity::default(),
            Sleeping::disabled(),
            Transform::from_xyz(ee_face(0.16) + half, SLAVE_YZ.0, SLAVE_YZ.1),
        ))
        .id();
    let rows = run_rig_steps(&mut app, rig, (2.0 / GAME_DT) as u64);
    let dt = GAME_DT / 16.0;
    let integral: f64 = rows.iter().map(|r| r.contact_force * dt).sum();
    let v = app.world().get::<Velocity>(body).unwrap().linear;
    let p = (m * v.x) as f64;
    let delivered = app
        .world()
        .get::<RigWorld>(rig)
        .unwrap()
        .proxies
        .delivered
        .x as f64;
    println!("box: m·v {p} N·s, ∫F dt {integral} N·s, delivered {delivered} N·s");
    assert!(p > 0.01, "the box was pushed: {p} N·s");
    assert!(rel(p, integral) < 0.01, "m·v {p} vs ∫F dt {integral}");
    assert!(rel(p, delivered) < 1e-4, "m·v {p} vs delivered {delivered}");
}

/// The x-y gantry against the frictionless 45° wall at 64 Hz (multirate, multibody joints in
/// the rig's world, the y channel scripted through `ScriptedChannels`): the felt vector equals
/// the contact vector within 1 % and each axis's felt force the runner's at 1 ms (multibody
/// joints) within 1 % (issue 24).
#[test]
fn multirate_gantry_against_a_45_degree_wall_at_64_hz_feels_the_contact_vector() {
    use pneumatic_teleop::bevy_plugin::{ChannelReadouts, ScriptedChannels, TeleopForceVectors};
    let mut s = scenario("multi_axis/gantry_wall45_5m.toml");
    s.config.joints = pneumatic_teleop::rig::build::JointMode::Multibody;
    let reference = scenario::run(&s, |_| {}).unwrap();
    let (mut app, rig) = multirate_app(&s);
    app.world_mut()
        .entity_mut(rig)
        .insert(ScriptedChannels(vec![(
            "y".into(),
            s.config.drives["y"].clone(),
        )]));
    let pneumatic_teleop::scenario::config::Obstacle::Plane(plane) =
        s.config.slave.obstacles[0].clone()
    else {
        panic!("the scenario's wall is a plane");
    };
    let (point, normal) = (plane.point, plane.normal);
    let n = Vec3::new(normal[0] as f32, normal[1] as f32, normal[2] as f32).normalize();
    app.world_mut().spawn((
        RigidBody::Fixed,
        Collider::halfspace(n).unwrap(),
        CollisionGroups::new(
            Group::GROUP_3,
            pneumatic_teleop::bevy_plugin::END_EFFECTOR_GROUP,
        ),
        Transform::from_xyz(point[0] as f32, point[1] as f32, point[2] as f32),
    ));
    let frames = (s.config.duration / GAME_DT).round() as u64;
    let rows = run_rig_steps(&mut app, rig, frames);
    let v = *app.world().get::<TeleopForceVectors>(rig).unwrap();
    let y = app.world().get::<ChannelReadouts>(rig).unwrap().0[0].readout;
    let x = rows.last().unwrap();
    let (fx, fy) = (
        reference.summary.steady.f_hand_n,
        reference.channels[0].summary.steady.f_hand_n,
    );
    println!(
        "gantry 64 Hz: felt {:?} contact {:?}; x {} / {fx}, y {} / {fy}",
        v.felt, v.contact, x.felt_force, y.felt_force
    );
    let mag = v.contact.length();
    assert!(
        mag > 5.0 && (v.felt - v.contact).length() <= 0.01 * mag,
        "{v:?}"
    );
    assert!(
        rel(x.felt_force, fx) < 0.01,
        "x felt {} vs runner {fx}",
        x.felt_force
    );
    assert!(
        rel(y.felt_force, fy) < 0.01,
        "y felt {} vs runner {fy}",
        y.felt_force
    );
}

/// Synthetic mouse, keyboard and gamepad input through `TeleopInputPlugin` moves each channel's
/// hand as `TeleopInputMap` maps it: a 100 px drag right at 0.1 mm/px is 10 mm on x, a drag up
/// on the gantry map is +y, a key held for 32 frames at 20 mm/s is 10 mm, a full stick likewise;
/// the release key lets go (Released) and force mode gives HandForce (issue 24).
#[test]
fn synthetic_mouse_keyboard_and_gamepad_input_move_the_hand_as_mapped() {
    use bevy::input::gamepad::{Gamepad, GamepadAxis};
    use bevy::input::keyboard::{Key, KeyboardInput};
    use bevy::input::mouse::{MouseButtonInput, MouseMotion};
    use bevy::input::{ButtonState, InputPlugin};
    use pneumatic_teleop::bevy_plugin::{
        ChannelInputs, HandInputMode, TeleopInputMap, TeleopInputPlugin,
    };
    let s = scenario("multi_axis/gantry_wall45_5m.toml");
    let mut app = app_with(true, PneumaticTeleopPlugin::default(), GAME_DT);
    app.add_plugins((InputPlugin, TeleopInputPlugin));
    app.insert_resource(TeleopInputMap::gantry_xy());
    let rig = spawn(&mut app, &TeleopRigSpec::from_scenario(&s), None);
    for _ in 0..3 {
        app.update();
    }
    let base_x = app
        .world()
        .get::<TeleopRigState>(rig)
        .unwrap()
        .x_master_initial;
    let hand = |app: &App| -> (f64, f64) {
        let x = match *app.world().get::<OperatorInput>(rig).unwrap() {
            OperatorInput::HandPosition { x_h, .. } => x_h,
            other => panic!("x: {other:?}"),
        };
        let y = match app.world().get::<ChannelInputs>(rig).unwrap().0[0].input {
            OperatorInput::HandPosition { x_h, .. } => x_h,
            other => panic!("y: {other:?}"),
        };
        (x, y)
    };
    let (x0, y0) = hand(&app);
    assert!(
        (x0 - base_x).abs() < 1e-12,
        "no input, hand at the master: {x0} vs {base_x}"
    );
    // Drag: press, move 100 px right and 50 px up, release.
    let window = Entity::PLACEHOLDER;
    let button = |state| MouseButtonInput {
        button: MouseButton::Left,
        state,
        window,
    };
    app.world_mut().write_message(button(ButtonState::Pressed));
    app.world_mut().write_message(MouseMotion {
        delta: Vec2::new(100.0, -50.0),
    });
    app.update();
    app.world_mut().write_message(button(ButtonState::Released));
    app.update();
    let (x1, y1) = hand(&app);
    assert!(((x1 - x0) - 0.01).abs() < 1e-9, "drag right: {} m", x1 - x0);
    assert!(((y1 - y0) - 0.005).abs() < 1e-9, "drag up: {} m", y1 - y0);
    // A key held for 32 frames of 1/64 s at 20 mm/s: 10 mm.
    let key = |code, state| KeyboardInput {
        key_code: code,
        logical_key: Key::Unidentified(bevy::input::keyboard::NativeKey::Unidentified),
        state,
        text: None,
        repeat: false,
        window,
    };
    app.world_mut()
        .write_message(key(KeyCode::ArrowRight, ButtonState::Pressed));
    for _ in 0..32 {
        app.update();
    }
    app.world_mut()
        .write_message(key(KeyCode::ArrowRight, ButtonState::Released));
    app.update();
    let (x2, _) = hand(&app);
    assert!(((x2 - x1) - 0.01).abs() < 1e-9, "key: {} m", x2 - x1);
    // A gamepad's left stick fully down for 32 frames: −10 mm on y.
    let mut pad = Gamepad::default();
    pad.analog_mut().set(GamepadAxis::LeftStickY, -1.0);
    let pad = app.world_mut().spawn(pad).id();
    for _ in 0..32 {
        app.update();
    }
    app.world_mut().entity_mut(pad).despawn();
    app.update();
    let (_, y3) = hand(&app);
    assert!(((y3 - y1) + 0.01).abs() < 1e-9, "stick: {} m", y3 - y1);
    // The release key lets go of the handle.
    app.world_mut()
        .write_message(key(KeyCode::Space, ButtonState::Pressed));
    app.update();
    assert_eq!(
        *app.world().get::<OperatorInput>(rig).unwrap(),
        OperatorInput::Released
    );
    app.world_mut()
        .write_message(key(KeyCode::Space, ButtonState::Released));
    app.update();
    // Force mode: the commands are forces.
    app.world_mut()
        .write_message(key(KeyCode::Space, ButtonState::Pressed));
    app.world_mut().resource_mut::<TeleopInputMap>().mode = HandInputMode::Force;
    app.update();
    assert!(matches!(
        *app.world().get::<OperatorInput>(rig).unwrap(),
        OperatorInput::HandForce { .. }
    ));
}

/// Runs `app` at 64 Hz in wall-clock time (game time = wall time, as a game runs) until the
/// rig's own real-time clock reaches `seconds` (at most ten times that in wall time, for a
/// loaded machine), returning the driven channel's readout per frame and the
/// `HapticDeviceLost` messages.
fn run_real_time(
    app: &mut App,
    rig: Entity,
    seconds: f64,
) -> (
    Vec<TeleopReadout>,
    Vec<pneumatic_teleop::bevy_plugin::HapticDeviceLost>,
) {
    use pneumatic_teleop::bevy_plugin::HapticDeviceLost;
    let start = std::time::Instant::now();
    let (mut rows, mut lost) = (Vec::new(), Vec::new());
    let mut frame = 0u32;
    let rig_time = |rows: &Vec<TeleopReadout>| rows.last().map_or(0.0, |r| r.time);
    while rig_time(&rows) < seconds && start.elapsed().as_secs_f64() < 10.0 * seconds {
        app.update();
        frame += 1;
        if app.world().get::<TeleopRigState>(rig).is_some() {
            rows.push(*app.world().get::<TeleopReadout>(rig).unwrap());
        }
        let msgs = app.world().resource::<Messages<HapticDeviceLost>>();
        lost.extend(msgs.iter_current_update_messages().cloned());
        let next = Duration::from_secs_f64(frame as f64 * GAME_DT);
        std::thread::sleep(next.saturating_sub(start.elapsed()));
    }
    (rows, lost)
}

/// A loopback device (a simulated hand: 0.5 kg on a 300 N/m spring to an intended position
/// 30 mm behind the wall, 20 N·s/m) on its own thread at 1 kHz closes the loop with the rig,
/// which steps in real time on its own thread; the game runs at 64 Hz. In steady contact the
/// felt force equals the headless runner's with the hand held where the device's hand settled,
/// within 1 % (issue 24; a static equilibrium, so the device's timing jitter does not enter),
/// and equals the device's own spring force. A device that stalls sends the rig to its passive
/// fallback: one `HapticDeviceLost` message, the controllers off, the rig still stepping, no
/// panic.
#[test]
fn a_loopback_device_closes_the_loop_and_a_stalled_one_falls_back() {
    use pneumatic_teleop::bevy_plugin::{Controllers, HapticDeviceLink, LoopbackHand};
    let s = scenario("wall_5m.toml");
    let mut app = app_with(true, PneumaticTeleopPlugin::default(), GAME_DT);
    let rig = spawn(&mut app, &TeleopRigSpec::from_scenario(&s), None);
    spawn_wall(&mut app, ee_face(0.16), true);
    let x_ref = 0.19;
    let hand = LoopbackHand::new(0.5, 300.0, 20.0, vec![Some(x_ref)]);
    app.world_mut()
        .entity_mut(rig)
        .insert(HapticDeviceLink::new(hand));
    let (rows, lost) = run_real_time(&mut app, rig, 4.0);
    assert!(lost.is_empty(), "{lost:?}");
    let last = *rows.last().unwrap();
    assert!(last.in_contact && last.time >= 4.0, "{last:?}");
    let tail = &rows[rows.len() * 7 / 8..];
    let felt = tail.iter().map(|r| r.felt_force).sum::<f64>() / tail.len() as f64;
    let x_h = tail.iter().map(|r| r.x_hand).sum::<f64>() / tail.len() as f64;
    let s_hold = scenario_edit(
        "wall_5m.toml",
        &[(
            "profile = { kind = \"ramp\", to = 0.2, start = 0.2, duration = 2.0 }",
            &format!("profile = {{ kind = \"hold\", value = {x_h} }}"),
        )],
    );
    let reference = scenario::run(&s_hold, |_| {}).unwrap();
    let felt_r = reference.summary.steady.f_hand_n;
    println!(
        "loopback: felt {felt} N at x_h {x_h} m; runner {felt_r} N; spring {} N",
        300.0 * (x_ref - x_h)
    );
    assert!(
        felt > 5.0 && rel(felt, felt_r) < 0.01,
        "felt {felt} vs runner {felt_r}"
    );
    // The device's hand is in equilibrium: its spring carries what it feels (1 %: the hand's
    // damper at the residual motion).
    assert!(rel(300.0 * (x_ref - x_h), felt) < 0.01);

    // A device that stops answering after 0.5 s.
    let mut app = app_with(true, PneumaticTeleopPlugin::default(), GAME_DT);
    let rig = spawn(&mut app, &TeleopRigSpec::from_scenario(&s), None);
    spawn_wall(&mut app, ee_face(0.16), true);
    let mut hand = LoopbackHand::new(0.5, 300.0, 20.0, vec![Some(x_ref)]);
    hand.stall_after = Some(500);
    app.world_mut()
        .entity_mut(rig)
        .insert(HapticDeviceLink::new(hand));
    let (rows, lost) = run_real_time(&mut app, rig, 1.5);
    assert_eq!(lost.len(), 1, "{lost:?}");
    assert!(app
        .world()
        .get::<HapticDeviceLink>(rig)
        .unwrap()
        .in_fallback());
    let ctrls = app.world().get::<Controllers>(rig).unwrap();
    assert!(ctrls.0.iter().all(|c| !c.enabled), "{ctrls:?}");
    let last = rows.last().unwrap();
    assert!(last.time >= 1.5 && last.x_master.is_finite(), "{last:?}");
    assert_eq!(last.felt_force, 0.0, "released hand");
}

/// `P_eq` of eq. 17 (docs/model.md): the bias pressure at which a valve opening fills from the
/// supply `p_s` as fast as it vents to `p_t`, with ISO 6358 flow of critical ratio `b` through
/// equal conductances, `p_s·ψ(P/p_s) = P·ψ(p_t/P)`, solved by bisection (independent of the
/// library's solver).
fn p_eq_iso6358(p_s: f64, p_t: f64, b: f64) -> f64 {
    let psi = |r: f64| {
        if r <= b {
            1.0
        } else {
            (1.0 - ((r - b) / (1.0 - b)).powi(2)).max(0.0).sqrt()
        }
    };
    let g = |p: f64| p_s * psi(p / p_s) - p * psi(p_t / p);
    let (mut lo, mut hi) = (p_t, p_s);
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if g(mid) > 0.0 {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
}

/// Rig files as Bevy assets with hot reload: a rig loaded through the asset server runs; its
/// file edited to a lower supply pressure and reloaded rebinds the rig, whose `P_eq` moves to
/// eq. 17's value for the new supply (bisection above; 5.311 bar at 7.013 bar as docs/model.md
/// gives); the file edited into invalid XML and reloaded keeps the last good rig running and
/// reports the typed error on the source (issue 24).
#[test]
fn a_rig_asset_hot_reloads_a_changed_supply_and_keeps_the_rig_on_a_broken_file() {
    use bevy::asset::{AssetPlugin, AssetServer};
    use pneumatic_teleop::bevy_plugin::{Controllers, TeleopAssetsPlugin, TeleopRigSource};
    let dir = std::env::temp_dir().join(format!("pneumatic_teleop_assets_{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let urdf =
        std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("urdf/teleop_5m.urdf"))
            .unwrap();
    let supply = "<reservoir name=\"supply\" pressure=\"701325\"/>";
    assert!(urdf.contains(supply));
    std::fs::write(dir.join("rig.urdf"), &urdf).unwrap();
    let mut app = app_with(true, PneumaticTeleopPlugin::default(), GAME_DT);
    app.add_plugins(AssetPlugin {
        file_path: dir.display().to_string(),
        ..Default::default()
    })
    .add_plugins(TeleopAssetsPlugin);
    let handle = app.world().resource::<AssetServer>().load("rig.urdf");
    let source = app
        .world_mut()
        .spawn(TeleopRigSource::rig(handle, None))
        .id();
    let p_eq = |app: &mut App, generation: u64| -> f64 {
        for _ in 0..500 {
            app.update();
            std::thread::sleep(Duration::from_millis(2));
            let src = app.world().get::<TeleopRigSource>(source).unwrap();
            if let (Some(rig), true) = (src.rig, src.generation == generation) {
                if app.world().get::<TeleopRigState>(rig).is_some() {
                    app.update();
                    return app.world().get::<Controllers>(rig).unwrap().0[0].p_eq;
                }
            }
        }
        let src = app.world().get::<TeleopRigSource>(source).unwrap();
        let state = match &src.asset {
            pneumatic_teleop::bevy_plugin::RigSourceAsset::Rig(h) => {
                format!(
                    "{:?}",
                    app.world().resource::<AssetServer>().load_state(h.id())
                )
            }
            _ => String::new(),
        };
        panic!("generation {generation} never ran: {src:?}, load state {state}");
    };
    let (p_t, b) = (101325.0, 0.3);
    let p1 = p_eq(&mut app, 1);
    let expected1 = p_eq_iso6358(701325.0, p_t, b);
    assert!(
        (expected1 - 5.311e5).abs() < 1e2,
        "eq. 17 at 7.013 bar: {expected1}"
    );
    assert!(rel(p1, expected1) < 1e-6, "P_eq {p1} vs {expected1}");
    // Hot reload: the supply lowered to 6.013 bar.
    std::fs::write(
        dir.join("rig.urdf"),
        urdf.replace(supply, "<reservoir name=\"supply\" pressure=\"601325\"/>"),
    )
    .unwrap();
    app.world().resource::<AssetServer>().reload("rig.urdf");
    let p2 = p_eq(&mut app, 2);
    let expected2 = p_eq_iso6358(601325.0, p_t, b);
    assert!(
        rel(p2, expected2) < 1e-6,
        "reloaded P_eq {p2} vs {expected2}"
    );
    let running = app
        .world()
        .get::<TeleopRigSource>(source)
        .unwrap()
        .rig
        .unwrap();
    // A broken edit: the rig keeps running, the source reports the error.
    std::fs::write(dir.join("rig.urdf"), urdf.replace("</robot>", "")).unwrap();
    app.world().resource::<AssetServer>().reload("rig.urdf");
    let mut error = None;
    for _ in 0..500 {
        app.update();
        std::thread::sleep(Duration::from_millis(2));
        error = app
            .world()
            .get::<TeleopRigSource>(source)
            .unwrap()
            .error
            .clone();
        if error.is_some() {
            break;
        }
    }
    let error = error.expect("the broken file is reported");
    assert!(error.contains("rig.urdf"), "{error}");
    let src = app.world().get::<TeleopRigSource>(source).unwrap();
    assert_eq!((src.rig, src.generation), (Some(running), 2));
    assert!(app.world().get::<TeleopRigState>(running).is_some());
    let _ = std::fs::remove_dir_all(&dir);
}

/// `spec.transform` places a multirate rig: the 5 m rig turned into a Y-up world and moved 2 m,
/// pushed against a wall placed by the same transform, feels what the untransformed rig feels
/// (the runner's 16.48 N steady wall force within 1 %), with impulse and multibody joints.
#[test]
fn a_transformed_multirate_rig_meets_a_wall_placed_by_the_same_transform() {
    let s = scenario("wall_5m.toml");
    let reference = scenario::run(&s, |_| {}).unwrap();
    for joints in [
        pneumatic_teleop::rig::build::JointMode::Impulse,
        pneumatic_teleop::rig::build::JointMode::Multibody,
    ] {
        let mut app = app_with(true, PneumaticTeleopPlugin::default(), GAME_DT);
        let mut spec = TeleopRigSpec::from_scenario(&s);
        spec.stepping = RigStepping::Multirate {
            max_step: 1e-3,
            joints,
        };
        let place = Transform::from_xyz(0.5, 1.0, -2.0)
            .with_rotation(Quat::from_rotation_x(-std::f32::consts::FRAC_PI_2));
        spec.transform = place;
        let rig = spawn(&mut app, &spec, Some(script_of(&s)));
        let face = ee_face(0.16);
        app.world_mut().spawn((
            RigidBody::Fixed,
            Collider::cuboid(0.05, 0.1, 0.1),
            Transform::from_translation(place.transform_point(Vec3::new(
                face + 0.05,
                SLAVE_YZ.0,
                SLAVE_YZ.1,
            )))
            .with_rotation(place.rotation),
        ));
        let rows = run_rig_steps(&mut app, rig, (5.0 / GAME_DT) as u64);
        let felt = steady(&rows, |r| r.felt_force);
        let felt_r = reference.summary.steady.f_hand_n;
        println!("{joints:?}: felt {felt} vs {felt_r}");
        assert!(
            rel(felt, felt_r) < 0.01,
            "{joints:?}: felt {felt} vs runner {felt_r}"
        );
    }
}
