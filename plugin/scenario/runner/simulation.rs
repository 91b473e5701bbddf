//! The running simulation: the Rapier world, the rig and the operator, one physics step at a time.

use super::obstacles::{build_obstacles, Built, G_OBSTACLE, G_RIG};
use super::{
    build_rig, ChannelInstance, Drive, Group, HashMap, InteractionGroups, InteractionTestMode,
    OperatorConfig, OperatorState, PhysicsWorld, PneumaticSystem, ProxySet, Real, RigInstance,
    RigidBodyHandle, Scenario, ScenarioError, TraceRow, Vector, WorldClock,
};

/// A running simulation.
pub struct Simulation {
    /// The Rapier world.
    pub world: PhysicsWorld,
    /// The rig in it.
    pub rig: RigInstance,
    /// Index of the channel being driven.
    pub channel: usize,
    /// The scenario.
    pub scenario: Scenario,
    /// Simulated time \[s\].
    pub time: f64,
    /// Steps taken.
    pub steps: u64,
    /// The scenario channel's operator.
    pub(super) op: OperatorState,
    pub(super) controller_switched: bool,
    pub(super) _built: Built,
    pub(super) fault_active: Vec<bool>,
    pub(super) fault_target: Vec<usize>,
    pub(super) faults_active: usize,
    /// The rig's other channels, in rig order, each with its operator (if any).
    pub(super) drives: Vec<ChannelDrive>,
    /// The obstacles' own world when the scenario sets `world_step` (multirate); `world` then
    /// holds the rig and the proxies of the obstacles near its end effectors.
    pub game: Option<GameWorld>,
}

/// The world of the obstacles in a multirate run (`world_step`; [`crate::coupling::multirate`]).
pub struct GameWorld {
    /// The obstacles' Rapier world, stepped once per world step.
    pub world: PhysicsWorld,
    /// Proxies of its colliders near the rig's end effectors, in the rig's world.
    pub proxies: ProxySet,
    /// How the rig's steps nest in a world step.
    pub clock: WorldClock,
    /// Rig steps taken in the current world step.
    pub substep: usize,
}

/// A channel other than the scenario's: its operator (`[drives.<name>]`, or none: a free
/// master) and that operator's state.
#[derive(Clone, Debug)]
pub(super) struct ChannelDrive {
    /// Channel index in the rig.
    pub(super) channel: usize,
    /// Master cylinder index.
    pub(super) master: usize,
    pub(super) op: Option<OperatorConfig>,
    /// That operator's state.
    pub(super) state: OperatorState,
}

/// Rig colliders: group 1; the end effector `ee`: groups 1 and 2 (touches obstacles).
fn set_rig_groups(rig: &RigInstance, ee: &str, world: &mut PhysicsWorld) {
    for (link, cols) in &rig.colliders {
        let m = if link == ee {
            G_RIG | G_OBSTACLE
        } else {
            G_RIG
        };
        for c in cols {
            if let Some(co) = world.colliders.get_mut(*c) {
                co.set_collision_groups(InteractionGroups::new(
                    m,
                    Group::ALL,
                    InteractionTestMode::And,
                ));
            }
        }
    }
}

/// A multirate run's rig world: the rig built again in a world of its own with `world`'s
/// gravity and parameters (returned with its instance), and the [`GameWorld`] around it with a
/// placeholder world, for the caller to fill with the obstacles' world.
fn multirate_worlds(
    scenario: &Scenario,
    ee: &str,
    initial: &HashMap<String, f64>,
    world_step: f64,
    world: &PhysicsWorld,
) -> Result<(PhysicsWorld, RigInstance, GameWorld), ScenarioError> {
    let cfg = &scenario.config;
    let clock = WorldClock::new(world_step, cfg.physics_step).ok_or_else(|| {
        ScenarioError::invalid(
            &scenario.file,
            "world_step",
            "not a valid world step".into(),
        )
    })?;
    let mut inner = PhysicsWorld::new();
    inner.gravity = world.gravity;
    inner.integration_parameters = world.integration_parameters;
    let mut rig = build_rig(
        &scenario.rig,
        &scenario.circuit,
        cfg.joints,
        initial,
        &mut inner.bodies,
        &mut inner.colliders,
        &mut inner.impulse_joints,
        &mut inner.multibody_joints,
    )?;
    if let Some(h) = cfg.pneumatic_substep {
        rig.system.network.h_max = h;
    }
    rig.system.scheme = cfg.coupling.scheme();
    set_rig_groups(&rig, ee, &mut inner);
    let tool = rig
        .channels
        .iter()
        .flat_map(|c| c.sensor.colliders.iter().copied())
        .collect();
    Ok((
        inner,
        rig,
        GameWorld {
            world: PhysicsWorld::new(),
            proxies: ProxySet::new(tool),
            clock,
            substep: 0,
        },
    ))
}

impl Simulation {
    /// Builds the world for `scenario`.
    #[expect(
        clippy::too_many_lines,
        reason = "builds the world, the rig, the obstacles and the initial state in order; each stage needs the handles of the ones before"
    )]
    pub fn new(scenario: &Scenario) -> Result<Self, ScenarioError> {
        let cfg = &scenario.config;
        let f = &scenario.file;
        let mut world = PhysicsWorld::new();
        world.gravity = Vector::new(0.0, 0.0, -9.81);
        world.integration_parameters.dt = cfg.physics_step as Real;
        if let Some(n) = cfg.solver_iterations {
            world.integration_parameters.num_solver_iterations = n;
        }
        let ip = &mut world.integration_parameters;
        if let Some(f) = cfg.contact_frequency {
            ip.contact_softness.natural_frequency = f as Real;
            ip.static_contact_softness.natural_frequency = f as Real;
        }
        if let Some(z) = cfg.contact_damping_ratio {
            ip.contact_softness.damping_ratio = z as Real;
            ip.static_contact_softness.damping_ratio = z as Real;
        }
        let ch = scenario.channel_spec()?.clone();
        let mut initial = HashMap::new();
        if let Some(x) = cfg.initial_master {
            initial.insert(ch.master.clone(), x);
        }
        if let Some(x) = cfg.initial_slave {
            initial.insert(ch.slave.clone(), x);
        }
        let mut rig = build_rig(
            &scenario.rig,
            &scenario.circuit,
            cfg.joints,
            &initial,
            &mut world.bodies,
            &mut world.colliders,
            &mut world.impulse_joints,
            &mut world.multibody_joints,
        )?;
        if let Some(h) = cfg.pneumatic_substep {
            rig.system.network.h_max = h;
        }
        rig.system.scheme = cfg.coupling.scheme();
        let channel = rig
            .channels
            .iter()
            .position(|c| c.name == ch.name)
            .ok_or_else(|| {
                ScenarioError::invalid(
                    f,
                    "channel",
                    format!("the rig has no channel `{}`", ch.name),
                )
            })?;
        let chi = rig.channels[channel].clone();
        set_rig_groups(&rig, &ch.end_effector, &mut world);
        let x_m0 = rig.system.positions()[chi.master];
        let x_s0 = rig.system.positions()[chi.slave];
        let built = build_obstacles(scenario, &mut world, &rig, &chi, x_s0)
            .map_err(|m| ScenarioError::invalid(f, "slave", m))?;
        // The explicit hand coupling's stable step (scenario::divergence).
        let m_rod = rig
            .system
            .generators
            .get(chi.master)
            .map_or(f64::NAN, |g| g.rod_mass(&world.bodies, &world.colliders));
        let hand = &scenario.hand;
        let dt_stable = crate::scenario::divergence::stable_step(
            m_rod,
            hand.stiffness.value,
            hand.damping.value,
        );
        if cfg.physics_step > dt_stable && !cfg.allow_unstable_step {
            return Err(ScenarioError::invalid(
                f,
                "physics_step",
                format!(
                    "{} s is above the rig's stable step {:.4} s (explicit hand spring \
                     k_h = {} N/m and damper B_h = {} N·s/m on the {:.3} kg master rod); take \
                     a smaller step, or set allow_unstable_step = true to run it anyway",
                    cfg.physics_step, dt_stable, hand.stiffness.value, hand.damping.value, m_rod
                ),
            ));
        }
        // The other channels, with their operators.
        let drives: Vec<ChannelDrive> = rig
            .channels
            .iter()
            .enumerate()
            .filter(|(i, _)| *i != channel)
            .map(|(i, c)| {
                let x0 = rig.system.positions()[c.master];
                ChannelDrive {
                    channel: i,
                    master: c.master,
                    op: cfg.drives.get(&c.name).cloned(),
                    state: OperatorState::at(x0),
                }
            })
            .collect();
        // A world-space hand path: each channel's hand follows its master axis's share of it.
        let mut own = scenario.clone();
        let mut drives = drives;
        if let Some(path) = cfg.hand_path.clone() {
            let masters: Vec<(String, [f64; 3])> = rig
                .channels
                .iter()
                .map(|c| (c.name.clone(), rig.system.axis(c.master)))
                .collect();
            for (i, (ni, ai)) in masters.iter().enumerate() {
                for (nj, aj) in &masters[i + 1..] {
                    let c = ai[0] * aj[0] + ai[1] * aj[1] + ai[2] * aj[2];
                    if c.abs() > 1e-6 {
                        return Err(ScenarioError::invalid(
                            f,
                            "hand_path",
                            format!(
                                "the master axes of channels `{ni}` and `{nj}` are not \
                                 orthogonal ({:.3}°): a world-space path maps onto a Cartesian \
                                 master only; drive the channels one by one with [operator] \
                                 and [drives.*]",
                                c.clamp(-1.0, 1.0).acos().to_degrees()
                            ),
                        ));
                    }
                }
            }
            let op = |axis| OperatorConfig {
                drive: Drive::HandPosition,
                profile: crate::scenario::config::Profile::Path {
                    path: Box::new(path.clone()),
                    axis,
                },
                disturbance: None,
            };
            own.config.operator = op(masters[channel].1);
            for d in &mut drives {
                d.op = Some(op(masters[d.channel].1));
            }
        }
        let game = match cfg.world_step {
            Some(ws) => {
                let (inner, inner_rig, mut game) =
                    multirate_worlds(scenario, &ch.end_effector, &initial, ws, &world)?;
                // The first build's rig leaves the obstacles' world (the obstacles were placed
                // against it); the same rig, built again, steps in `inner`.
                for h in rig.links.values() {
                    world.remove_body(*h);
                }
                world.integration_parameters.dt = ws as Real;
                game.world = std::mem::replace(&mut world, inner);
                rig = inner_rig;
                Some(game)
            }
            None => None,
        };
        let fault_target = cfg
            .faults
            .iter()
            .enumerate()
            .map(|(i, fault)| scenario.fault_target(i, fault))
            .collect::<Result<Vec<_>, _>>()?;
        // Initial hand at the master.
        Ok(Self {
            world,
            rig,
            channel,
            scenario: own,
            time: 0.0,
            steps: 0,
            op: OperatorState::at(x_m0),
            controller_switched: false,
            _built: built,
            fault_active: vec![false; cfg.faults.len()],
            fault_target,
            faults_active: 0,
            drives,
            game,
        })
    }

    /// Dynamic or fixed bodies created for the slave's obstacles, in scenario order (held mode:
    /// the two vise walls; a box or plate: its moving body), in [`Self::obstacle_world`].
    pub fn obstacle_bodies(&self) -> &[RigidBodyHandle] {
        &self._built.bodies
    }

    /// The world the obstacles live in: the obstacles' own world in a multirate run
    /// (`world_step`), else the one world.
    pub fn obstacle_world(&self) -> &PhysicsWorld {
        self.game.as_ref().map_or(&self.world, |g| &g.world)
    }

    /// Whether `body` of [`Self::world`] is a proxy of an obstacle (multirate runs).
    pub fn is_proxy(&self, body: RigidBodyHandle) -> bool {
        self.game.as_ref().is_some_and(|g| g.proxies.is_proxy(body))
    }

    /// The spring plates as `(anchor, plate, stiffness [N/m])` (`scenario::energy`).
    pub fn springs(&self) -> &[(RigidBodyHandle, RigidBodyHandle, f64)] {
        &self._built.springs
    }

    /// The coupled pneumatic system.
    pub fn system(&self) -> &PneumaticSystem {
        &self.rig.system
    }

    /// The driven channel.
    pub fn channel(&self) -> &ChannelInstance {
        &self.rig.channels[self.channel]
    }

    /// Advances one physics step and returns the state at its end.
    // The physics-step bracket (pre_step, operator load at the kick time, Rapier step,
    // post_step, hand, trace) in the order it must happen; split, that order would be hidden.
    pub fn step(&mut self) -> TraceRow {
        let cfg = &self.scenario.config;
        let dt = cfg.physics_step;
        let t = self.time;
        // Indices only (no clone of the channel: the steady loop must not allocate).
        let (ch_master, ch_controller) = {
            let c = &self.rig.channels[self.channel];
            (c.master, c.controller)
        };
        if let (Some(ts), Some(ci)) = (cfg.controller.switch_off_at_s, ch_controller) {
            if !self.controller_switched && t >= ts - 1e-12 {
                self.rig.system.network.set_controller_enabled(ci, false);
                self.controller_switched = true;
            }
        }
        self.update_faults(t);
        let cfg = &self.scenario.config;
        if let Some(g) = self.game.as_mut().filter(|g| g.substep == 0) {
            // A world step starts: mirror the obstacles near the end effectors.
            let ws = g.clock.world_dt as Real;
            g.proxies.sync(
                &mut self.world,
                &g.world.bodies,
                &g.world.colliders,
                ws,
                |_| false,
            );
        }
        let w = &mut self.world;
        self.rig.system.set_step(dt);
        self.rig.system.pre_step(
            &w.integration_parameters,
            &mut w.bodies,
            &mut w.impulse_joints,
            &mut w.multibody_joints,
        );
        // The operator's load, explicit: evaluated at the scheme's kick time with the rod in
        // its predicted kick state (`PneumaticSystem::kick_state`).
        let hand = &self.scenario.hand;
        let (f_load, jump) =
            self.op
                .load(&self.rig.system, hand, Some(&cfg.operator), ch_master, t);
        self.rig.system.add_rod_load(
            &mut w.bodies,
            &mut w.impulse_joints,
            &mut w.multibody_joints,
            ch_master,
            f_load,
            jump,
            // Explicit (stable up to ≈ 2·sqrt(m_p/k_h), 40 ms for the default hand): an
            // implicit hand adds a sub-step error that costs more at 1/60 s than it buys.
            0.0,
            0.0,
        );
        // The other channels' operators, the same way.
        for d in &mut self.drives {
            let (f, j) = d
                .state
                .load(&self.rig.system, hand, d.op.as_ref(), d.master, t);
            if d.op.is_none() {
                continue;
            }
            self.rig.system.add_rod_load(
                &mut w.bodies,
                &mut w.impulse_joints,
                &mut w.multibody_joints,
                d.master,
                f,
                j,
                0.0,
                0.0,
            );
        }
        w.step();
        // Every channel's contact impulse of this step, read once (the sensors remember the
        // warm-start seeds Rapier re-applies in the next step).
        for ch in &mut self.rig.channels {
            ch.sensor
                .after_step(&w.narrow_phase, &w.colliders, &w.integration_parameters);
        }
        self.rig
            .system
            .post_step(&w.bodies, &w.impulse_joints, &w.multibody_joints);
        if let Some(g) = self.game.as_mut() {
            g.proxies.after_rig_step(w);
            g.substep += 1;
            if g.substep == g.clock.substeps {
                // The world step ends: the tool's momentum to the obstacles, the world's step.
                let ws = g.clock.world_dt as Real;
                g.proxies.apply_forces(&mut g.world.bodies, ws);
                g.world.step();
                g.proxies.remove_forces(&mut g.world.bodies);
                g.substep = 0;
            }
        }
        let sys = &self.rig.system;
        self.op
            .end(sys, hand, Some(&cfg.operator), ch_master, (t, dt));
        for d in &mut self.drives {
            d.state.end(sys, hand, d.op.as_ref(), d.master, (t, dt));
        }
        self.time = (self.steps + 1) as f64 * dt;
        self.steps += 1;
        self.row()
    }
}

impl Simulation {
    /// The trace row of the scenario's channel for the current state (forces: those of the
    /// last step).
    pub fn row(&self) -> TraceRow {
        self.row_of(self.channel, self.op.last.0, self.op.last.1)
    }

    /// Names of the rig's other channels, in the order of [`Self::channel_rows`].
    pub fn other_channels(&self) -> Vec<String> {
        self.drives
            .iter()
            .map(|d| self.rig.channels[d.channel].name.clone())
            .collect()
    }

    /// Calls `f(k, row)` with the trace row of each of the rig's other channels (`k` in the
    /// order of [`Self::other_channels`]); a channel without an operator reports zero hand
    /// force and the master's position as the hand's.
    pub fn channel_rows(&self, mut f: impl FnMut(usize, TraceRow)) {
        for (k, d) in self.drives.iter().enumerate() {
            f(k, self.row_of(d.channel, d.state.last.0, d.state.last.1));
        }
    }

    /// The trace row of channel `ci` with the hand force `f_hand` \[N\] and position `x_hand`
    /// \[m\] of its operator.
    fn row_of(&self, ci: usize, f_hand: f64, x_hand: f64) -> TraceRow {
        let ch = &self.rig.channels[ci];
        let sys = &self.rig.system;
        let axis = sys.end[ch.slave].axis;
        let f_contact = ch.sensor.step_axial_force(axis);
        let line =
            |l: Option<usize>| l.map_or(f64::NAN, |i| sys.network.line_inlet_flow(&sys.state, i));
        let spool = |v: Option<usize>| v.map_or(f64::NAN, |i| sys.state.spools[i].x);
        let volt = |v: Option<usize>| v.map_or(f64::NAN, |i| sys.state.voltage[i]);
        // Line flow sign: positive from master towards slave.
        let line_dir = |l: Option<usize>, node: usize| {
            l.map_or(f64::NAN, |i| {
                let spec = &sys.network.spec().lines[i];
                let from_master = spec.from == sys.network.spec().nodes[node].name;
                if from_master {
                    line(Some(i))
                } else {
                    -line(Some(i))
                }
            })
        };
        let _ = line;
        let s = sys.channel_sample(ch.master, ch.slave, ch.nodes);
        TraceRow {
            t_s: self.time,
            x_hand_m: x_hand,
            x_master_m: s.x_master,
            x_slave_m: s.x_slave,
            v_master_m_s: s.v_master,
            v_slave_m_s: s.v_slave,
            f_hand_n: f_hand,
            f_contact_n: f_contact,
            p_m1_pa: s.p[0],
            p_m2_pa: s.p[1],
            p_s1_pa: s.p[2],
            p_s2_pa: s.p[3],
            mdot_l1_kg_s: line_dir(ch.lines[0], ch.nodes[0]),
            mdot_l2_kg_s: line_dir(ch.lines[1], ch.nodes[1]),
            spool_1: spool(ch.valves[0]),
            spool_2: spool(ch.valves[1]),
            u_1_v: volt(ch.valves[0]),
            u_2_v: volt(ch.valves[1]),
            faults_active: self.faults_active as f64,
        }
    }

    /// Total gas mass in the rig's network \[kg\].
    pub fn gas_mass(&self) -> f64 {
        self.rig.system.network.total_mass(&self.rig.system.state)
    }
}
