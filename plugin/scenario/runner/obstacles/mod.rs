//! What the slave touches, as Rapier bodies: one file per obstacle kind, each implementing
//! [`ObstacleKind`] (its field checks, its triangles if it reads a file, its start-overlap test, its Rapier bodies, colliders and
//! joints, and its reference load), and the held-slave vise. A new kind is a new file here
//! with its TOML fields (a `Deserialize` struct) and an `ObstacleKind` impl, one variant of
//! [`Obstacle`] wrapping it and one arm of [`Obstacle::kind`].
//!
//! Along the slave axis (`position` is the slave cylinder coordinate \[m\] at which the end
//! effector's front face just touches the obstacle): [`wall`], [`sliding_box`],
//! [`spring_plate`]. In world space (every channel's end effector can touch them): [`plane`],
//! [`cuboid`], [`sphere`], [`mesh`].

use super::mesh::TriangleMesh;
use super::{Obstacle, Scenario, ScenarioError, SlaveMode};
use crate::pneumatics::params::Bound;
use crate::reference::ReferenceLoad;
use crate::rig::build::{ChannelInstance, RigInstance};
use rapier3d::parry::query::intersection_test;
use rapier3d::prelude::{
    CoefficientCombineRule, Collider, ColliderBuilder, Group, InteractionGroups,
    InteractionTestMode, PhysicsWorld, Pose, Real, RigidBodyBuilder, RigidBodyHandle, Rotation,
    Shape, SharedShape, Vector,
};
use std::path::Path;

pub mod cuboid;
pub mod mesh;
pub mod plane;
pub mod sliding_box;
pub mod sphere;
pub mod spring_plate;
pub mod wall;

pub use cuboid::Cuboid;
pub use mesh::Mesh;
pub use plane::Plane;
pub use sliding_box::SlidingBox;
pub use sphere::Sphere;
pub use spring_plate::SpringPlate;
pub use wall::Wall;

/// One obstacle kind: what the runner does with it, from the scenario check to the reference.
pub(crate) trait ObstacleKind {
    /// Checks the kind's fields; errors name the key as `slave.obstacles[i].<field>`.
    fn check(&self, at: &FieldCheck<'_>) -> Result<(), ScenarioError>;

    /// Refuses an obstacle that overlaps the end effector at the rig's initial pose (it would
    /// shove the slave, or tunnel, on the first step). `mesh`: the loaded triangles of a `mesh`
    /// obstacle.
    fn check_start(&self, site: &Site<'_>, mesh: Option<&TriangleMesh>) -> Result<(), String>;

    /// Reads the obstacle's triangles, if it has some (`mesh`; default: none), from a file
    /// relative to the scenario's folder `base`; errors name the key through `at`.
    fn load_mesh(
        &self,
        _at: &FieldCheck<'_>,
        _base: &Path,
    ) -> Result<Option<TriangleMesh>, ScenarioError> {
        Ok(None)
    }

    /// Inserts the obstacle's bodies, colliders and joints into `site.world` and records them in
    /// `site.built`.
    fn build(&self, site: &mut Site<'_>, mesh: Option<&TriangleMesh>) -> Result<(), String>;

    /// The obstacle as the Rapier-free reference's slave load, with contact stiffness
    /// `wall_stiffness` \[N/m\], if the reference models it (default: it does not).
    fn reference_load(&self, _wall_stiffness: f64) -> Option<ReferenceLoad> {
        None
    }
}

impl Obstacle {
    /// The obstacle's kind, for the runner.
    pub(crate) fn kind(&self) -> &dyn ObstacleKind {
        match self {
            Obstacle::Wall(o) => o,
            Obstacle::Plane(o) => o,
            Obstacle::Cuboid(o) => o,
            Obstacle::Mesh(o) => o,
            Obstacle::Sphere(o) => o,
            Obstacle::Box(o) => o,
            Obstacle::SpringPlate(o) => o,
        }
    }
}

/// Reads the triangles of every obstacle that has some (the `mesh` kind,
/// [`ObstacleKind::load_mesh`]; paths relative to `base`), aligned with `obstacles` (`None` for
/// the other kinds). Errors name the scenario file and the obstacle's key.
pub(super) fn load_meshes(
    obstacles: &[Obstacle],
    file: &str,
    base: &Path,
) -> Result<Vec<Option<TriangleMesh>>, ScenarioError> {
    obstacles
        .iter()
        .enumerate()
        .map(|(index, o)| o.kind().load_mesh(&FieldCheck { file, index }, base))
        .collect()
}

/// The field checks of obstacle `index` of scenario `file`, each naming its key as
/// `slave.obstacles[index].<field>` and using the parameters' shared bounds.
pub(crate) struct FieldCheck<'a> {
    /// Scenario file label.
    pub(crate) file: &'a str,
    /// Index of the obstacle in `slave.obstacles`.
    pub(crate) index: usize,
}

impl FieldCheck<'_> {
    /// The error for field `k`.
    pub(crate) fn invalid(&self, k: &str, message: String) -> ScenarioError {
        let key = format!("slave.obstacles[{}].{k}", self.index);
        ScenarioError::invalid(self.file, &key, message)
    }

    /// `v` (field `k`) within bound `b`.
    pub(crate) fn bound(&self, k: &str, v: f64, b: Bound) -> Result<(), ScenarioError> {
        if b.admits(v) {
            Ok(())
        } else {
            Err(self.invalid(k, format!("{v} must be {}", b.describe())))
        }
    }

    /// `v` (field `k`) through the numeric gate `g` ([`crate::rig::gate`]: what reaches
    /// Rapier's `f32`).
    pub(crate) fn gate(&self, k: &str, v: f64, g: Gate) -> Result<(), ScenarioError> {
        g(v).map_err(|m| self.invalid(k, m))
    }

    /// `v` finite and ≥ 0.
    pub(crate) fn non_negative(&self, k: &str, v: f64) -> Result<(), ScenarioError> {
        self.bound(k, v, Bound::NonNegative)
    }

    /// Every component of the vector `a` through the numeric gate `g`, named `k[j]`.
    pub(crate) fn each(&self, k: &str, a: &[f64; 3], g: Gate) -> Result<(), ScenarioError> {
        a.iter()
            .enumerate()
            .try_for_each(|(j, v)| self.gate(&format!("{k}[{j}]"), *v, g))
    }

    /// An optional `friction` coefficient, in `[0, gate::MAX_FRICTION]` ([`crate::rig::gate::friction`]).
    pub(crate) fn friction(&self, mu: Option<f64>) -> Result<(), ScenarioError> {
        mu.map_or(Ok(()), |m| {
            self.gate("friction", m, crate::rig::gate::friction)
        })
    }
}

/// One function of the numeric gate ([`crate::rig::gate`]): the bound in words if violated.
pub(crate) type Gate = fn(f64) -> Result<(), String>;

/// What the slave end effector touches, as built.
#[derive(Clone, Debug, Default)]
pub(crate) struct Built {
    pub(crate) bodies: Vec<RigidBodyHandle>,
    /// Spring plates as `(anchor, plate, stiffness [N/m])`: the spring is the prismatic joint's
    /// position motor along the anchor's x axis, at rest when the plate sits on the anchor.
    pub(crate) springs: Vec<(RigidBodyHandle, RigidBodyHandle, f64)>,
}

/// Collision groups: obstacles interact only with the end effector (and the floor with boxes).
pub(crate) const G_RIG: Group = Group::GROUP_1;
pub(crate) const G_OBSTACLE: Group = Group::GROUP_2;
pub(crate) const G_FLOOR: Group = Group::GROUP_3;

/// Where obstacles go: the world, the slave's channel at its initial pose, and the end
/// effector's extent along and across the slave axis; with what has been built so far.
pub(crate) struct Site<'w> {
    /// The world the obstacles are inserted into.
    pub(crate) world: &'w mut PhysicsWorld,
    /// The slave's channel.
    pub(crate) ch: &'w ChannelInstance,
    /// Index of the obstacle in `slave.obstacles` (for messages).
    pub(crate) index: usize,
    /// Slave axis, world frame, unit.
    pub(crate) axis: Vector,
    /// Rotation taking +x to the slave axis.
    pub(crate) rot: Rotation,
    /// World-frame front (+axis) and back (−axis) face positions of the end effector along
    /// the axis at the initial pose \[m\].
    pub(crate) front: f64,
    pub(crate) back: f64,
    /// The end effector's lateral centre (its centre without the axial part) \[m\].
    pub(crate) lateral: Vector,
    /// Half the lateral size of walls and plates \[m\].
    pub(crate) lat_half: Real,
    /// The slave's initial cylinder coordinate \[m\].
    pub(crate) x_s0: f64,
    /// The bodies built so far.
    pub(crate) built: Built,
}

impl Site<'_> {
    /// Collision groups of an obstacle touching only the end effector.
    pub(crate) fn obstacle_groups() -> InteractionGroups {
        InteractionGroups::new(G_OBSTACLE, G_OBSTACLE, InteractionTestMode::And)
    }

    /// Collision groups of an obstacle touching the end effector and a floor.
    pub(crate) fn on_floor_groups() -> InteractionGroups {
        InteractionGroups::new(
            G_OBSTACLE | G_FLOOR,
            G_OBSTACLE | G_FLOOR,
            InteractionTestMode::And,
        )
    }

    /// World position along the axis of the end effector's front face with the slave at
    /// cylinder coordinate `x` \[m\].
    pub(crate) fn face_at(&self, x: f64) -> f64 {
        self.front + (x - self.x_s0)
    }

    /// A fixed wall slab (0.1 m thick) whose face at `face` (along the axis) looks towards −axis
    /// (`facing_back`: the slave meets it moving forward) or +axis.
    pub(crate) fn wall(&mut self, face: f64, facing_back: bool) -> RigidBodyHandle {
        let t: Real = 0.05;
        let c = if facing_back {
            self.lateral + self.axis * (face as Real + t)
        } else {
            self.lateral + self.axis * (face as Real - t)
        };
        let body = self
            .world
            .insert_body(RigidBodyBuilder::fixed().pose(Pose::from_parts(c, self.rot)));
        self.world.insert_collider(
            ColliderBuilder::cuboid(t, self.lat_half, self.lat_half)
                .collision_groups(Self::obstacle_groups()),
            Some(body),
        );
        body
    }

    /// A fixed body with `shape` at `pose`, with Coulomb coefficient `friction` (default 0) as
    /// the contact's (rule `Min`: not averaged with the end effector's default 0.5).
    pub(crate) fn fixed_solid(&mut self, pose: Pose, shape: SharedShape, friction: Option<f64>) {
        let body = self.world.insert_body(RigidBodyBuilder::fixed().pose(pose));
        self.world.insert_collider(
            ColliderBuilder::new(shape)
                .friction(friction.unwrap_or(0.0) as Real)
                .friction_combine_rule(CoefficientCombineRule::Min)
                .collision_groups(Self::obstacle_groups()),
            Some(body),
        );
        self.built.bodies.push(body);
    }

    /// A fixed 10 m × 10 m floor slab whose top face's centre is `top` (world), touching only
    /// bodies in the floor group, with Coulomb coefficient `mu` combined by `rule`.
    pub(crate) fn floor(&mut self, top: Vector, mu: f64, rule: CoefficientCombineRule) {
        let body = self
            .world
            .insert_body(RigidBodyBuilder::fixed().translation(top - Vector::new(0.0, 0.0, 0.05)));
        self.world.insert_collider(
            ColliderBuilder::cuboid(5.0, 5.0, 0.05)
                .friction(mu as Real)
                .friction_combine_rule(rule)
                .collision_groups(InteractionGroups::new(
                    G_FLOOR,
                    G_FLOOR,
                    InteractionTestMode::And,
                )),
            Some(body),
        );
    }

    /// Start check of an obstacle along the axis whose contact position is `position` \[m\].
    pub(crate) fn check_axis_start(&self, position: f64) -> Result<(), String> {
        let (i, x_s0) = (self.index, self.x_s0);
        // 1 µm: the initial position comes from Rapier's f32 pose (ulp ≈ 3e-8 m here).
        if position < x_s0 - 1e-6 {
            return Err(format!(
                "obstacles[{i}] at position {position} m overlaps the end effector at t = 0 \
                 (the slave starts at {x_s0:.6} m; place obstacles at ≥ that or set \
                 initial_slave below {position} m)"
            ));
        }
        Ok(())
    }

    /// Start check of a world-space solid `shape` at `pose`.
    pub(crate) fn check_solid_start(&self, pose: &Pose, shape: &dyn Shape) -> Result<(), String> {
        if touches_ee(self.world, self.ch, pose, shape)? {
            return Err(format!(
                "obstacles[{}] overlaps the end effector at t = 0 (move it away from the tool)",
                self.index
            ));
        }
        Ok(())
    }
}

/// A world vector from three coordinates \[m\].
pub(crate) fn vector(c: &[f64; 3]) -> Vector {
    Vector::new(c[0] as Real, c[1] as Real, c[2] as Real)
}

/// World-frame front (+axis) and back (−axis) face positions of the end effector, along `axis`,
/// and its lateral centre.
pub(crate) fn ee_extent(
    world: &PhysicsWorld,
    ch: &ChannelInstance,
    axis: Vector,
) -> Option<(f64, f64, Vector, Vector)> {
    let mut lo = f64::INFINITY;
    let mut hi = f64::NEG_INFINITY;
    let mut mins = Vector::splat(Real::MAX);
    let mut maxs = Vector::splat(-Real::MAX);
    for p in ee_corners(world, ch)? {
        mins = mins.min(p);
        maxs = maxs.max(p);
        let d = p.dot(axis) as f64;
        lo = lo.min(d);
        hi = hi.max(d);
    }
    if !lo.is_finite() {
        return None;
    }
    let centre = (mins + maxs) * 0.5;
    let lateral = centre - axis * centre.dot(axis);
    Some((hi, lo, lateral, (maxs - mins) * 0.5))
}

/// Whether `shape` at `pose` intersects any end-effector collider at the rig's initial pose.
fn touches_ee(
    world: &PhysicsWorld,
    ch: &ChannelInstance,
    pose: &Pose,
    shape: &dyn Shape,
) -> Result<bool, String> {
    for (ee_pose, co) in ee_poses(world, ch).ok_or("end-effector collider missing")? {
        let hit = intersection_test(&ee_pose, co.shape(), pose, shape)
            .map_err(|_| "unsupported shape pair for the start-state check".to_string())?;
        if hit {
            return Ok(true);
        }
    }
    Ok(false)
}

/// The end effector's colliders with their world poses at the rig's initial pose. Collider
/// poses are only synced from their bodies during a step; the rig was just moved to its
/// initial positions, so the body pose is composed with the local pose.
fn ee_poses<'w>(
    world: &'w PhysicsWorld,
    ch: &ChannelInstance,
) -> Option<Vec<(Pose, &'w Collider)>> {
    ch.sensor
        .colliders
        .iter()
        .map(|&c| {
            let co = world.colliders.get(c)?;
            let pose = match (co.parent(), co.position_wrt_parent()) {
                (Some(b), Some(local)) => *world.bodies.get(b)?.position() * *local,
                _ => *co.position(),
            };
            Some((pose, co))
        })
        .collect()
}

/// World-frame corners of the end effector colliders' bounding boxes at the rig's initial pose.
pub(crate) fn ee_corners(world: &PhysicsWorld, ch: &ChannelInstance) -> Option<Vec<Vector>> {
    let mut out = Vec::new();
    for (pose, co) in ee_poses(world, ch)? {
        let aabb = co.shape().compute_aabb(&pose);
        for i in 0..8 {
            out.push(Vector::new(
                if i & 1 == 0 { aabb.mins.x } else { aabb.maxs.x },
                if i & 2 == 0 { aabb.mins.y } else { aabb.maxs.y },
                if i & 4 == 0 { aabb.mins.z } else { aabb.maxs.z },
            ));
        }
    }
    (!out.is_empty()).then_some(out)
}

/// Builds what the slave touches: nothing (free), the vise (held), or every obstacle (first
/// all start checks, then all bodies, in scenario order).
pub(crate) fn build_obstacles(
    scenario: &Scenario,
    world: &mut PhysicsWorld,
    rig: &RigInstance,
    ch: &ChannelInstance,
    x_s0: f64,
) -> Result<Built, String> {
    let cfg = &scenario.config;
    let axis = rig.system.start[ch.slave].axis;
    let (front, back, lateral, half) =
        ee_extent(world, ch, axis).ok_or("the end effector has no collider")?;
    let mut site = Site {
        world,
        ch,
        index: 0,
        axis,
        rot: Rotation::from_rotation_arc(Vector::X, axis),
        front,
        back,
        lateral,
        lat_half: half.y.max(half.z).max(0.05) * 2.0,
        x_s0,
        built: Built::default(),
    };
    match cfg.slave.mode {
        SlaveMode::Free => {}
        SlaveMode::Held => {
            let stroke = rig.system.network.cylinder_stroke(ch.slave);
            vise(&mut site, cfg.slave.hold_position.unwrap_or(x_s0), stroke)?;
        }
        SlaveMode::Obstacles => {
            let obstacles = &cfg.slave.obstacles;
            let mesh = |i: usize| scenario.meshes.get(i).and_then(Option::as_ref);
            for (i, o) in obstacles.iter().enumerate() {
                site.index = i;
                o.kind().check_start(&site, mesh(i))?;
            }
            for (i, o) in obstacles.iter().enumerate() {
                site.index = i;
                o.kind().build(&mut site, mesh(i))?;
            }
        }
    }
    Ok(site.built)
}

/// The held slave's vise: two fixed walls closing on the end effector at hold position `x`
/// \[m\] (on the slave's `stroke` \[m\], where the slave starts).
fn vise(site: &mut Site<'_>, x: f64, stroke: f64) -> Result<(), String> {
    let x_s0 = site.x_s0;
    if !(x.is_finite() && (0.0..=stroke).contains(&x)) {
        return Err(format!(
            "hold_position {x} m outside the stroke [0, {stroke}] m"
        ));
    }
    // The vise closes on the slave where it starts; elsewhere it would overlap the end
    // effector (1 µm: the start comes from Rapier's f32 pose).
    if (x - x_s0).abs() > 1e-6 {
        return Err(format!(
            "hold_position {x} m differs from the slave's initial position {x_s0:.6} m: \
             the vise would overlap the end effector (set initial_slave = {x})"
        ));
    }
    let back_at = site.back + (x - x_s0);
    let front = site.wall(site.face_at(x), true);
    site.built.bodies.push(front);
    let back = site.wall(back_at, false);
    site.built.bodies.push(back);
    Ok(())
}
