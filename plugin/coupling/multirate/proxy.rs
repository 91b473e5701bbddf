//! A game world's colliders near the tool, mirrored into the rig's own Rapier world as proxies,
//! and the momentum the tool gave them handed back to the game's bodies.
//!
//! # Equations
//! At the start of world step `k` (time `t_k`, length `T`), every game collider whose bounding
//! box meets the tool's region (the tool colliders' box, grown by [`ProxySet::margin`] and the
//! tool's travel `|v|·T`) gets a proxy with its shape, pose, contact coefficients and groups:
//!
//! - no body or a fixed body → a fixed proxy;
//! - a kinematic body → a kinematic proxy moving at the game body's velocity over the step,
//!   `x(t_k + τ) = x_k + v_k·τ` (a position-based body's `v_k = (x_next − x_k)/T`);
//! - a dynamic body → a dynamic proxy with the body's mass, inertia, centre of mass, damping,
//!   gravity scale and locked axes, started at the body's pose and velocity.
//!
//! The rig then takes its `N` own steps (`T/N` each); after each, [`ImpulseMeter`] gives the
//! momentum `J_j` the tool transferred to each proxy and the contact point `p_j`, which add up to
//!
//! ```text
//! J = Σ_j J_j   [N·s]        L = Σ_j (p_j − c_j) × J_j   [N·m·s]   (c_j: the proxy's centre of mass)
//! ```
//!
//! A dynamic proxy also carries the environment force the game applied beyond what the proxies
//! reproduce, estimated from the last world step (mass `m`, velocities `v` at the step's start
//! and end, gravity `g`, step `T`, the tool's momentum `J` and the proxy's own end velocity
//! `v'` after the rig's steps):
//!
//! ```text
//! J_game = m·(v_k+1 − v_k) − m·g·T − J              (everything but gravity and the tool, game)
//! J_rig  = m·(v'_k+1 − v_k) − m·g·T − J − f_e,k·T   (the proxy's contacts with other proxies)
//! f_e,k+1 = (J_game − J_rig)/T                      [N]
//! ```
//!
//! so a joint, a spring or a game force on the body acts inside the world step too (lagged by
//! one world step), while contacts the proxies reproduce (a floor, a wall) are not counted twice.
//!
//! The game body receives `J` and `L` as a constant force `J/T` \[N\] and torque `L/T` \[N·m\] over its
//! world step ([`ProxySet::apply_forces`] before the game's step, [`ProxySet::remove_forces`]
//! after it), so the momentum the tool lost inside the rig's world is exactly the momentum the
//! game body gains: the multirate coupling conserves momentum. A constant force rather than an
//! impulse at `t_k` makes the game body follow the proxy's path over the step (both ramp the same
//! velocity change); an impulse at `t_k` would put it `J·T/(2m)` ahead, which the next step's
//! proxy would meet as a jump.
//!
//! # Source
//! The intermediate representation of haptic rendering (Adachi et al. 1995; Mark et al. 1996,
//! "Adding force feedback to graphics systems"): a local model of the environment near the tool,
//! refreshed at the visual rate and touched at the haptic rate. Here the local model is the
//! game's own geometry and dynamics, simulated by Rapier beside the rig.
//!
//! # Limitations
//! - Within a world step a dynamic proxy feels the tool, gravity and the other proxies, not game
//!   forces, joints or bodies outside the region; it is reset to the game's state every world
//!   step, so that error does not accumulate.
//! - Kinematic proxies move at constant velocity over the world step (first order in `T` for an
//!   accelerating kinematic body).
//! - The region test walks every game collider (`O(colliders)` bounding-box tests per world step;
//!   a few µs per thousand colliders).
//! - Proxies copy the shape once, when created: a game collider whose shape changes keeps its old
//!   proxy until it leaves the region.
//! - Normal impulses only (see [`ImpulseMeter`]).

use super::impulse::ImpulseMeter;
use rapier3d::prelude::*;

/// What a proxy mirrors.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ProxyKind {
    /// A collider without a body, or on a fixed body.
    Fixed,
    /// A collider on a kinematic body.
    Kinematic,
    /// A collider on a dynamic body: the tool's momentum goes back to it.
    Dynamic,
}

/// One game body (with all its colliders), or one game collider without a body, mirrored in the
/// rig's world.
#[derive(Clone, Debug)]
pub struct Proxy {
    /// The game collider that brought the proxy in (for a body: one of its colliders).
    pub game_collider: ColliderHandle,
    /// The game body, if any.
    pub game_body: Option<RigidBodyHandle>,
    /// What it mirrors.
    pub kind: ProxyKind,
    /// The proxy body in the rig's world.
    pub body: RigidBodyHandle,
    /// The proxy colliders in the rig's world (one per non-sensor collider of the game body).
    pub colliders: Vec<ColliderHandle>,
    /// Momentum the tool transferred to the proxy over the current world step, world frame
    /// \[N·s\].
    pub impulse: Vector,
    /// Angular momentum the tool transferred about the proxy's centre of mass over the current
    /// world step, world frame \[N·m·s\].
    pub angular_impulse: Vector,
    /// Environment force on a dynamic proxy over the current world step, world frame \[N\]:
    /// what the game's world did to the body in its last step beyond gravity, the tool and what
    /// the proxy's own contacts reproduced (joints, springs, game forces, unmirrored bodies;
    /// module docs).
    pub environment_force: Vector,
    /// The game body's velocity at the start of the current world step \[m/s\].
    start_velocity: Vector,
    /// Whether the proxy has run a world step (so the environment force can be estimated).
    seen_before: bool,
    seen: bool,
}

/// The proxies of one rig (module docs).
#[derive(Clone, Debug)]
pub struct ProxySet {
    /// Margin \[m\] around the tool within which game colliders are mirrored (default 0.05 m).
    pub margin: Real,
    /// Meters the tool's contacts in the rig's world.
    pub meter: ImpulseMeter,
    proxies: Vec<Proxy>,
    /// Forces and torques \[N, N·m\] added to game bodies for the current world step.
    applied: Vec<(RigidBodyHandle, Vector, Vector)>,
    /// Momentum handed to game bodies since the start \[N·s\].
    pub delivered: Vector,
}

/// Bounding box of `co` at its body's current pose (collider poses are synced from bodies only
/// during a step).
fn collider_aabb(co: &Collider, bodies: &RigidBodySet) -> Aabb {
    match (
        co.parent().and_then(|b| bodies.get(b)),
        co.position_wrt_parent(),
    ) {
        (Some(rb), Some(local)) => co.shape().compute_aabb(&(*rb.position() * *local)),
        _ => co.compute_aabb(),
    }
}

impl ProxySet {
    /// Proxies for the tool made of `tool`'s colliders (in the rig's world).
    pub fn new(tool: Vec<ColliderHandle>) -> Self {
        Self {
            margin: 0.05,
            meter: ImpulseMeter::new(tool),
            proxies: Vec::new(),
            applied: Vec::new(),
            delivered: Vector::ZERO,
        }
    }

    /// The proxies now in the rig's world.
    pub fn proxies(&self) -> &[Proxy] {
        &self.proxies
    }

    /// Whether `body` (rig world) is a proxy.
    pub fn is_proxy(&self, body: RigidBodyHandle) -> bool {
        self.proxies.iter().any(|p| p.body == body)
    }

    /// The tool's region for a world step of `world_dt` \[s\] (module docs).
    pub fn region(&self, rig: &PhysicsWorld, world_dt: Real) -> Option<Aabb> {
        let mut region: Option<Aabb> = None;
        let mut speed: Real = 0.0;
        for &c in &self.meter.tool {
            let Some(co) = rig.colliders.get(c) else {
                continue;
            };
            let aabb = collider_aabb(co, &rig.bodies);
            region = Some(region.map_or(aabb, |r| r.merged(&aabb)));
            if let Some(rb) = co.parent().and_then(|b| rig.bodies.get(b)) {
                speed = speed.max(rb.linvel().length());
            }
        }
        region.map(|r| r.loosened(self.margin + 2.0 * speed * world_dt))
    }

    /// Start of a world step of `world_dt` \[s\]: mirrors the game colliders near the tool into
    /// `rig` (creating, updating and removing proxies). `skip(h)` excludes game colliders (e.g.
    /// the game's own copy of the rig); sensors and disabled colliders are never mirrored.
    pub fn sync(
        &mut self,
        rig: &mut PhysicsWorld,
        game_bodies: &RigidBodySet,
        game_colliders: &ColliderSet,
        world_dt: Real,
        skip: impl Fn(ColliderHandle) -> bool,
    ) {
        for p in &mut self.proxies {
            p.seen = false;
        }
        let Some(region) = self.region(rig, world_dt) else {
            return;
        };
        for (h, co) in game_colliders.iter() {
            if co.is_sensor() || !co.is_enabled() || skip(h) {
                continue;
            }
            if !collider_aabb(co, game_bodies).intersects(&region) {
                continue;
            }
            let body = co
                .parent()
                .and_then(|b| game_bodies.get(b).map(|rb| (b, rb)));
            let same = |p: &Proxy| match body {
                Some((b, _)) => p.game_body == Some(b),
                None => p.game_body.is_none() && p.game_collider == h,
            };
            let i = match self.proxies.iter().position(same) {
                Some(i) => i,
                None => {
                    let p = create_proxy(rig, h, co, body, game_colliders);
                    self.proxies.push(p);
                    self.proxies.len() - 1
                }
            };
            let p = &mut self.proxies[i];
            if !p.seen {
                p.seen = true;
                update_proxy(rig, p, co, body, world_dt);
                p.impulse = Vector::ZERO;
                p.angular_impulse = Vector::ZERO;
            }
        }
        let rig_world = rig;
        self.proxies.retain(|p| {
            if !p.seen {
                rig_world.remove_body(p.body);
            }
            p.seen
        });
    }

    /// After each of the rig's steps: meters the tool's contacts and adds them to the proxies.
    pub fn after_rig_step(&mut self, rig: &PhysicsWorld) {
        self.meter.after_step(&rig.narrow_phase, &rig.colliders);
        for pi in self.meter.pairs() {
            let Some(p) = self
                .proxies
                .iter_mut()
                .find(|p| p.colliders.contains(&pi.other))
            else {
                continue;
            };
            p.impulse += pi.impulse;
            if let Some(rb) = rig.bodies.get(p.body) {
                p.angular_impulse += (pi.point - rb.center_of_mass()).cross(pi.impulse);
            }
        }
    }

    /// Before the game's step of `world_dt` \[s\]: adds each dynamic proxy's momentum as a
    /// force and torque on its game body (module docs). Call [`Self::remove_forces`] after the
    /// game's step.
    pub fn apply_forces(&mut self, game_bodies: &mut RigidBodySet, world_dt: Real) {
        self.applied.clear();
        for p in &self.proxies {
            let (ProxyKind::Dynamic, Some(b)) = (p.kind, p.game_body) else {
                continue;
            };
            if p.impulse == Vector::ZERO && p.angular_impulse == Vector::ZERO {
                continue;
            }
            let Some(rb) = game_bodies.get_mut(b) else {
                continue;
            };
            let f = p.impulse / world_dt;
            let tau = p.angular_impulse / world_dt;
            rb.add_force(f, true);
            rb.add_torque(tau, true);
            self.delivered += p.impulse;
            self.applied.push((b, f, tau));
        }
    }

    /// After the game's step: takes back the forces of [`Self::apply_forces`] (Rapier keeps user
    /// forces until they are reset).
    pub fn remove_forces(&mut self, game_bodies: &mut RigidBodySet) {
        for (b, f, tau) in self.applied.drain(..) {
            if let Some(rb) = game_bodies.get_mut(b) {
                rb.add_force(-f, false);
                rb.add_torque(-tau, false);
            }
        }
    }
}

/// A new proxy of game collider `h` in `rig`.
fn create_proxy(
    rig: &mut PhysicsWorld,
    h: ColliderHandle,
    co: &Collider,
    body: Option<(RigidBodyHandle, &RigidBody)>,
    game_colliders: &ColliderSet,
) -> Proxy {
    let kind = match body.map(|(_, rb)| rb.body_type()) {
        None | Some(RigidBodyType::Fixed) => ProxyKind::Fixed,
        Some(RigidBodyType::Dynamic) => ProxyKind::Dynamic,
        Some(_) => ProxyKind::Kinematic,
    };
    let builder = match kind {
        ProxyKind::Fixed => RigidBodyBuilder::fixed(),
        ProxyKind::Kinematic => RigidBodyBuilder::kinematic_velocity_based(),
        ProxyKind::Dynamic => RigidBodyBuilder::dynamic(),
    };
    let mut rb = builder.can_sleep(false).build();
    if let (ProxyKind::Dynamic, Some((_, g))) = (kind, body) {
        let mut mprops = g.mass_properties().local_mprops;
        if mprops.mass() == 0.0 {
            // Before the game's first step Rapier has not gathered the body's mass yet.
            let mut c = g.clone();
            c.recompute_mass_properties_from_colliders(game_colliders);
            mprops = c.mass_properties().local_mprops;
        }
        rb.set_additional_mass_properties(mprops, false);
        rb.set_linear_damping(g.linear_damping());
        rb.set_angular_damping(g.angular_damping());
        rb.set_gravity_scale(g.gravity_scale(), false);
        rb.set_locked_axes(g.locked_axes(), false);
        rb.set_dominance_group(g.dominance_group());
    }
    let body_handle = rig.insert_body(rb);
    let copy = |co: &Collider| {
        let local = co.position_wrt_parent().copied().unwrap_or(Pose::IDENTITY);
        ColliderBuilder::new(co.shared_shape().clone())
            .position(local)
            .density(0.0)
            .friction(co.friction())
            .friction_combine_rule(co.friction_combine_rule())
            .restitution(co.restitution())
            .restitution_combine_rule(co.restitution_combine_rule())
            .collision_groups(co.collision_groups())
            .solver_groups(co.solver_groups())
            .active_collision_types(co.active_collision_types())
            .contact_skin(co.contact_skin())
            .build()
    };
    let sources: Vec<&Collider> = match body {
        Some((_, g)) => g
            .colliders()
            .iter()
            .filter_map(|c| game_colliders.get(*c))
            .filter(|c| !c.is_sensor() && c.is_enabled())
            .collect(),
        None => vec![co],
    };
    let colliders = sources
        .into_iter()
        .map(|c| rig.insert_collider(copy(c), Some(body_handle)))
        .collect();
    Proxy {
        game_collider: h,
        game_body: body.map(|(b, _)| b),
        kind,
        body: body_handle,
        colliders,
        impulse: Vector::ZERO,
        angular_impulse: Vector::ZERO,
        environment_force: Vector::ZERO,
        start_velocity: body.map_or(Vector::ZERO, |(_, g)| g.linvel()),
        seen_before: false,
        seen: false,
    }
}

/// Puts proxy `p` at its game collider's state at the start of a world step of `world_dt`.
fn update_proxy(
    rig: &mut PhysicsWorld,
    p: &mut Proxy,
    co: &Collider,
    body: Option<(RigidBodyHandle, &RigidBody)>,
    world_dt: Real,
) {
    let gravity = rig.gravity;
    let Some(rb) = rig.bodies.get_mut(p.body) else {
        return;
    };
    let pose = match body {
        Some((_, g)) => *g.position(),
        // A collider without a body: its own pose (the proxy collider sits at identity).
        None => *co.position(),
    };
    match (p.kind, body) {
        (ProxyKind::Dynamic, Some((_, g))) => {
            let m = rb.mass();
            if m > 0.0 && rb.is_enabled() && p.seen_before {
                let gt = gravity * (rb.gravity_scale() * world_dt);
                let j = p.impulse;
                let j_game = (g.linvel() - p.start_velocity) * m - gt * m - j;
                let j_rig = (rb.linvel() - p.start_velocity) * m
                    - gt * m
                    - j
                    - p.environment_force * world_dt;
                p.environment_force = (j_game - j_rig) / world_dt;
            }
            p.seen_before = true;
            p.start_velocity = g.linvel();
            rb.reset_forces(false);
            rb.add_force(p.environment_force, true);
            rb.set_position(pose, true);
            rb.set_linvel(g.linvel(), true);
            rb.set_angvel(g.angvel(), true);
        }
        (ProxyKind::Kinematic, Some((_, g))) => {
            rb.set_position(pose, true);
            let (v, w) = if g.body_type() == RigidBodyType::KinematicPositionBased {
                // The game's target pose at the end of its step: mean velocity over the step.
                let next = g.next_position();
                let v = (next.translation - pose.translation) / world_dt;
                let dq = next.rotation * pose.rotation.inverse();
                let (axis, angle) = dq.to_axis_angle();
                (v, axis * (angle / world_dt))
            } else {
                (g.linvel(), g.angvel())
            };
            rb.set_linvel(v, true);
            rb.set_angvel(w, true);
        }
        _ => {
            if *rb.position() != pose {
                rb.set_position(pose, true);
            }
        }
    }
}
