//! What the slave touches: walls, boxes on a floor, spring plates, the held-slave vise, as Rapier bodies.

use super::{
    ChannelInstance, CoefficientCombineRule, Collider, ColliderBuilder, Group, InteractionGroups,
    InteractionTestMode, MotorModel, Obstacle, PhysicsWorld, Pose, PrismaticJointBuilder, Real,
    RigInstance, RigidBodyBuilder, RigidBodyHandle, Rotation, Scenario, Shape, SharedShape,
    SlaveMode, Vector,
};

/// What the slave end effector touches, as built.
#[derive(Clone, Debug, Default)]
pub(super) struct Built {
    pub(super) bodies: Vec<RigidBodyHandle>,
    /// Spring plates as `(anchor, plate, stiffness [N/m])`: the spring is the prismatic joint's
    /// position motor along the anchor's x axis, at rest when the plate sits on the anchor.
    pub(super) springs: Vec<(RigidBodyHandle, RigidBodyHandle, f64)>,
}

/// Collision groups: obstacles interact only with the end effector (and the floor with boxes).
pub(super) const G_RIG: Group = Group::GROUP_1;
pub(super) const G_OBSTACLE: Group = Group::GROUP_2;
pub(super) const G_FLOOR: Group = Group::GROUP_3;

/// World-frame front (+axis) and back (−axis) face positions of the end effector, along `axis`,
/// and its lateral centre.
pub(super) fn ee_extent(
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

/// Pose and shape of a world-space solid obstacle (cuboid, sphere, mesh with its loaded
/// triangles `mesh`).
fn world_solid(
    o: &Obstacle,
    mesh: Option<&Option<super::mesh::TriangleMesh>>,
) -> Result<(Pose, SharedShape), String> {
    let v = |c: &[f64; 3]| Vector::new(c[0] as Real, c[1] as Real, c[2] as Real);
    if let Obstacle::Mesh { offset, scale, .. } = o {
        let m = mesh.and_then(Option::as_ref).ok_or("mesh not loaded")?;
        let (k, d) = (scale.unwrap_or(1.0), offset.unwrap_or([0.0; 3]));
        let verts = m
            .vertices
            .iter()
            .map(|p| v(&[p[0] * k + d[0], p[1] * k + d[1], p[2] * k + d[2]]))
            .collect();
        let shape = SharedShape::trimesh(verts, m.triangles.clone())
            .map_err(|e| format!("the mesh is not a valid triangle mesh: {e:?}"))?;
        return Ok((Pose::IDENTITY, shape));
    }
    match o {
        Obstacle::Cuboid {
            centre,
            half_extents: h,
            yaw_deg,
            ..
        } => {
            let rot = Rotation::from_rotation_z(yaw_deg.unwrap_or(0.0).to_radians() as Real);
            Ok((
                Pose::from_parts(v(centre), rot),
                SharedShape::cuboid(h[0] as Real, h[1] as Real, h[2] as Real),
            ))
        }
        Obstacle::Sphere { centre, radius, .. } => Ok((
            Pose::from_translation(v(centre)),
            SharedShape::ball(*radius as Real),
        )),
        _ => Err("not a world-space solid".into()),
    }
}

/// A fixed 10 m × 10 m floor slab whose top face's centre is `top` (world), touching only
/// bodies in the floor group, with Coulomb coefficient `mu` combined by `rule`.
fn floor(world: &mut PhysicsWorld, top: Vector, mu: f64, rule: CoefficientCombineRule) {
    let body =
        world.insert_body(RigidBodyBuilder::fixed().translation(top - Vector::new(0.0, 0.0, 0.05)));
    world.insert_collider(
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

/// Whether `shape` at `pose` intersects any end-effector collider at the rig's initial pose.
fn touches_ee(
    world: &PhysicsWorld,
    ch: &ChannelInstance,
    pose: &Pose,
    shape: &dyn Shape,
) -> Result<bool, String> {
    for (ee_pose, co) in ee_poses(world, ch).ok_or("end-effector collider missing")? {
        let hit = rapier3d::parry::query::intersection_test(&ee_pose, co.shape(), pose, shape)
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

/// Unit vector along `n` (checked non-zero by the scenario loader).
fn plane_normal(n: &[f64; 3]) -> Vector {
    Vector::new(n[0] as Real, n[1] as Real, n[2] as Real).normalize()
}

/// World-frame corners of the end effector colliders' bounding boxes at the rig's initial pose.
fn ee_corners(world: &PhysicsWorld, ch: &ChannelInstance) -> Option<Vec<Vector>> {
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

#[expect(
    clippy::too_many_lines,
    reason = "one match arm per obstacle kind (wall, box, plate, vise), each a self-contained builder"
)]
pub(super) fn build_obstacles(
    scenario: &Scenario,
    world: &mut PhysicsWorld,
    rig: &RigInstance,
    ch: &ChannelInstance,
    x_s0: f64,
) -> Result<Built, String> {
    let cfg = &scenario.config;
    let axis = rig.system.start[ch.slave].axis;
    let rot = Rotation::from_rotation_arc(Vector::X, axis);
    let (front, back, lateral, half) =
        ee_extent(world, ch, axis).ok_or("the end effector has no collider")?;
    let face_at = |x: f64| front + (x - x_s0);
    let back_at = |x: f64| back + (x - x_s0);
    let lat_half = half.y.max(half.z).max(0.05) * 2.0;
    let obstacle_groups = InteractionGroups::new(G_OBSTACLE, G_OBSTACLE, InteractionTestMode::And);
    let mut built = Built::default();
    let wall = |world: &mut PhysicsWorld, face: f64, facing_back: bool| {
        let t: Real = 0.05;
        let c = if facing_back {
            lateral + axis * (face as Real + t)
        } else {
            lateral + axis * (face as Real - t)
        };
        let body = world.insert_body(RigidBodyBuilder::fixed().pose(Pose::from_parts(c, rot)));
        world.insert_collider(
            ColliderBuilder::cuboid(t, lat_half, lat_half).collision_groups(obstacle_groups),
            Some(body),
        );
        body
    };
    match cfg.slave.mode {
        SlaveMode::Free => {}
        SlaveMode::Held => {
            let x = cfg.slave.hold_position.unwrap_or(x_s0);
            let stroke = rig.system.network.cylinder_stroke(ch.slave);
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
            built.bodies.push(wall(world, face_at(x), true));
            built.bodies.push(wall(world, back_at(x), false));
        }
        SlaveMode::Obstacles => {
            // Start-state check: an obstacle face behind the slave's initial face would overlap
            // the end effector at t = 0 and shove it (or tunnel) on the first step.
            for (i, o) in cfg.slave.obstacles.iter().enumerate() {
                let p = match o {
                    Obstacle::Wall { position }
                    | Obstacle::Box { position, .. }
                    | Obstacle::SpringPlate { position, .. } => *position,
                    Obstacle::Plane { point, normal, .. } => {
                        // Every corner of the end effector's box on the outer side.
                        let n = plane_normal(normal);
                        let p0 = Vector::new(point[0] as Real, point[1] as Real, point[2] as Real);
                        let depth = ee_corners(world, ch)
                            .ok_or("the end effector has no collider")?
                            .iter()
                            .map(|c| (*c - p0).dot(n) as f64)
                            .fold(f64::INFINITY, f64::min);
                        if depth < -1e-6 {
                            return Err(format!(
                                "obstacles[{i}] (plane) cuts the end effector at t = 0: its \
                                 deepest corner is {:.6} m inside (move `point` along the \
                                 normal, or check the normal's sign: it points towards the tool)",
                                -depth
                            ));
                        }
                        continue;
                    }
                    Obstacle::Cuboid { .. } | Obstacle::Sphere { .. } | Obstacle::Mesh { .. } => {
                        let (pose, shape) = world_solid(o, scenario.meshes.get(i))?;
                        if touches_ee(world, ch, &pose, &*shape)? {
                            return Err(format!(
                                "obstacles[{i}] overlaps the end effector at t = 0 (move it \
                                 away from the tool)"
                            ));
                        }
                        continue;
                    }
                };
                // 1 µm: the initial position comes from Rapier's f32 pose (ulp ≈ 3e-8 m here).
                if p < x_s0 - 1e-6 {
                    return Err(format!(
                        "obstacles[{i}] at position {p} m overlaps the end effector at t = 0 \
                         (the slave starts at {x_s0:.6} m; place obstacles at ≥ that or set \
                         initial_slave below {p} m)"
                    ));
                }
            }
            for (i, o) in cfg.slave.obstacles.iter().enumerate() {
                match o {
                    Obstacle::Wall { position } => {
                        built.bodies.push(wall(world, face_at(*position), true))
                    }
                    Obstacle::Plane {
                        point,
                        normal,
                        friction,
                    } => {
                        let p0 = Vector::new(point[0] as Real, point[1] as Real, point[2] as Real);
                        let body = world.insert_body(RigidBodyBuilder::fixed().translation(p0));
                        world.insert_collider(
                            ColliderBuilder::new(SharedShape::halfspace(plane_normal(normal)))
                                .friction(friction.unwrap_or(0.0) as Real)
                                // The plane's coefficient is the contact's (not averaged with
                                // the end effector's default 0.5).
                                .friction_combine_rule(CoefficientCombineRule::Min)
                                .collision_groups(obstacle_groups),
                            Some(body),
                        );
                        built.bodies.push(body);
                    }
                    Obstacle::Cuboid {
                        friction,
                        mass: Some(mass),
                        floor_friction,
                        centre,
                        half_extents,
                        ..
                    } => {
                        // A free box on a floor: its collider's coefficient (rule Min) is the
                        // tool contact's; the floor's (rule Max, which takes precedence) makes
                        // the box–floor contact max(friction, floor_friction) = floor_friction
                        // (checked ≥ friction).
                        let (pose, shape) = world_solid(o, None)?;
                        let vol = 8.0 * half_extents.iter().product::<f64>();
                        let body = world
                            .insert_body(RigidBodyBuilder::dynamic().pose(pose).can_sleep(false));
                        world.insert_collider(
                            ColliderBuilder::new(shape)
                                .density((mass / vol) as Real)
                                .friction(friction.unwrap_or(0.0) as Real)
                                .friction_combine_rule(CoefficientCombineRule::Min)
                                .collision_groups(InteractionGroups::new(
                                    G_OBSTACLE | G_FLOOR,
                                    G_OBSTACLE | G_FLOOR,
                                    InteractionTestMode::And,
                                )),
                            Some(body),
                        );
                        let top = (centre[2] - half_extents[2]) as Real;
                        let under = Vector::new(centre[0] as Real, centre[1] as Real, top);
                        let mu = floor_friction.unwrap_or(0.5);
                        floor(world, under, mu, CoefficientCombineRule::Max);
                        built.bodies.push(body);
                    }
                    Obstacle::Cuboid { friction, .. }
                    | Obstacle::Sphere { friction, .. }
                    | Obstacle::Mesh { friction, .. } => {
                        let (pose, shape) = world_solid(o, scenario.meshes.get(i))?;
                        let body = world.insert_body(RigidBodyBuilder::fixed().pose(pose));
                        world.insert_collider(
                            ColliderBuilder::new(shape)
                                .friction(friction.unwrap_or(0.0) as Real)
                                .friction_combine_rule(CoefficientCombineRule::Min)
                                .collision_groups(obstacle_groups),
                            Some(body),
                        );
                        built.bodies.push(body);
                    }
                    Obstacle::Box {
                        position,
                        mass,
                        friction,
                        size,
                    } => {
                        let s = size.unwrap_or(0.1) as Real;
                        let face = face_at(*position) as Real;
                        let c = lateral + axis * (face + 0.5 * s);
                        let g = InteractionGroups::new(
                            G_OBSTACLE | G_FLOOR,
                            G_OBSTACLE | G_FLOOR,
                            InteractionTestMode::And,
                        );
                        let vol = s * s * s;
                        let body = world.insert_body(
                            RigidBodyBuilder::dynamic()
                                .pose(Pose::from_parts(c, rot))
                                .can_sleep(false),
                        );
                        world.insert_collider(
                            ColliderBuilder::cuboid(0.5 * s, 0.5 * s, 0.5 * s)
                                .density(*mass as Real / vol)
                                .friction(*friction as Real)
                                .friction_combine_rule(CoefficientCombineRule::Average)
                                .collision_groups(g),
                            Some(body),
                        );
                        // Floor under the box: top face at the box's bottom (gravity is −z).
                        let under = Vector::new(c.x, c.y, c.z - 0.5 * s);
                        floor(world, under, *friction, CoefficientCombineRule::Average);
                        built.bodies.push(body);
                    }
                    Obstacle::SpringPlate {
                        position,
                        stiffness,
                        damping,
                        mass,
                    } => {
                        let t: Real = 0.01;
                        let face = face_at(*position) as Real;
                        let c = lateral + axis * (face + t);
                        let m = mass.unwrap_or(0.1) as Real;
                        let anchor = world
                            .insert_body(RigidBodyBuilder::fixed().pose(Pose::from_parts(c, rot)));
                        let plate = world.insert_body(
                            RigidBodyBuilder::dynamic()
                                .pose(Pose::from_parts(c, rot))
                                .can_sleep(false),
                        );
                        let vol = 2.0 * t * (2.0 * lat_half) * (2.0 * lat_half);
                        world.insert_collider(
                            ColliderBuilder::cuboid(t, lat_half, lat_half)
                                .density(m / vol)
                                .collision_groups(obstacle_groups),
                            Some(plate),
                        );
                        let joint = PrismaticJointBuilder::new(Vector::X)
                            .motor_model(MotorModel::ForceBased)
                            .motor_position(0.0, *stiffness as Real, *damping as Real)
                            .motor_max_force(Real::MAX)
                            .build();
                        world.impulse_joints.insert(anchor, plate, joint, true);
                        built.bodies.push(plate);
                        built.springs.push((anchor, plate, *stiffness));
                    }
                }
            }
        }
    }
    Ok(built)
}
