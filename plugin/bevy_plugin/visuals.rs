//! Visuals for a spawned rig (cargo feature `bevy_render`): meshes from the URDF `<visual>`
//! elements ([`RigVisuals`]), and per-frame gizmos — arrows for the force the operator feels
//! (at the master handle) and the contact force (at the slave end effector), the hand target,
//! the chambers and the two long lines coloured by pressure (blue = exhaust, red = supply).

use super::components::*;
use bevy::prelude::*;

/// Adds rig meshes and force/pressure gizmos. Needs Bevy's renderer (`DefaultPlugins`).
pub struct PneumaticTeleopVisualsPlugin {
    /// Arrow length per newton [m/N].
    pub force_scale: f32,
}

impl Default for PneumaticTeleopVisualsPlugin {
    fn default() -> Self {
        Self { force_scale: 0.01 }
    }
}

/// Drawing settings, from the plugin.
#[derive(Resource, Clone, Copy, Debug, Reflect)]
#[reflect(Resource)]
pub struct TeleopVisualSettings {
    /// Arrow length per newton [m/N].
    pub force_scale: f32,
    /// Pressure drawn blue [Pa abs].
    pub p_low: f64,
    /// Pressure drawn red [Pa abs].
    pub p_high: f64,
}

/// Colour of the felt-force arrow.
pub const FELT_COLOUR: Color = Color::srgb(1.0, 0.85, 0.1);
/// Colour of the contact-force arrow.
pub const CONTACT_COLOUR: Color = Color::srgb(1.0, 0.2, 0.8);

impl Plugin for PneumaticTeleopVisualsPlugin {
    fn build(&self, app: &mut App) {
        app.insert_resource(TeleopVisualSettings {
            force_scale: self.force_scale,
            p_low: 101_325.0,
            p_high: 701_325.0,
        })
        .register_type::<TeleopVisualSettings>()
        .add_systems(Startup, thicker_gizmo_lines)
        .add_systems(Update, (spawn_rig_meshes, draw_rig_gizmos));
    }
}

/// Pressure colour: hue from blue (`p_low`) to red (`p_high`).
pub fn pressure_colour(p: f64, s: &TeleopVisualSettings) -> Color {
    let t = ((p - s.p_low) / (s.p_high - s.p_low)).clamp(0.0, 1.0) as f32;
    Color::hsl(240.0 * (1.0 - t), 0.9, 0.5)
}

/// 4 px gizmo lines, legible on a software renderer's screenshot.
fn thicker_gizmo_lines(mut store: ResMut<GizmoConfigStore>) {
    let (config, _) = store.config_mut::<DefaultGizmoConfigGroup>();
    config.line.width = 4.0;
}

/// Spawns one mesh child per URDF visual when a rig appears (and makes the link entities
/// visibility roots for them).
fn spawn_rig_meshes(
    mut commands: Commands,
    rigs: Query<&RigVisuals, Added<RigVisuals>>,
    mut meshes: ResMut<Assets<Mesh>>,
    mut materials: ResMut<Assets<StandardMaterial>>,
) {
    for vis in &rigs {
        for v in &vis.0 {
            commands.entity(v.link).insert(Visibility::default());
            let (mesh, fix) = match v.shape {
                VisualShape::Box { size } => (meshes.add(Cuboid::from_size(size)), Quat::IDENTITY),
                // Bevy's cylinder runs along y, URDF's along z.
                VisualShape::Cylinder { radius, length } => (
                    meshes.add(Cylinder::new(radius, length)),
                    Quat::from_rotation_x(std::f32::consts::FRAC_PI_2),
                ),
                VisualShape::Sphere { radius } => (meshes.add(Sphere::new(radius)), Quat::IDENTITY),
            };
            let [r, g, b, a] = v.rgba;
            let material = materials.add(StandardMaterial {
                base_color: Color::srgba(r, g, b, a),
                alpha_mode: if a < 1.0 {
                    AlphaMode::Blend
                } else {
                    AlphaMode::Opaque
                },
                perceptual_roughness: 0.5,
                ..default()
            });
            let mut t = v.origin;
            t.rotation *= fix;
            commands.spawn((Mesh3d(mesh), MeshMaterial3d(material), t, ChildOf(v.link)));
        }
    }
}

/// Front face (along `axis`) of the first collider of `link`.
fn collider_face(
    link: Entity,
    axis: Vec3,
    colliders: &Query<
        (
            &ChildOf,
            &GlobalTransform,
            &bevy_rapier3d::prelude::Collider,
        ),
        With<RigCollider>,
    >,
) -> Option<Vec3> {
    colliders
        .iter()
        .find(|(c, _, _)| c.parent() == link)
        .map(|(_, g, c)| {
            let half = c.raw.as_cuboid().map_or(0.0, |b| b.half_extents.x);
            g.translation() + axis * half
        })
}

/// Force arrows, hand target, chambers and lines.
// Draws one rig's gizmos (cylinders, pressures, forces) in z-order.
fn draw_rig_gizmos(
    mut gizmos: Gizmos,
    settings: Res<TeleopVisualSettings>,
    rigs: Query<(
        &TeleopRig,
        &TeleopRigState,
        &TeleopReadout,
        &GlobalTransform,
    )>,
    links: Query<&GlobalTransform>,
    colliders: Query<
        (
            &ChildOf,
            &GlobalTransform,
            &bevy_rapier3d::prelude::Collider,
        ),
        With<RigCollider>,
    >,
) {
    for (rig, state, r, root) in &rigs {
        let sys = &state.system;
        let ch = &rig.channel;
        let s = *settings;
        // Force arrows.
        let m_axis = sys.end[ch.master].axis;
        let s_axis = sys.end[ch.slave].axis;
        if let Some(p) = collider_face(rig.cylinders[ch.master].joint_entity, m_axis, &colliders) {
            let end = p + m_axis * (r.felt_force as f32 * s.force_scale);
            gizmos.arrow(p, end, FELT_COLOUR);
            // Hand target: where the hand is relative to the handle.
            let hand = p + m_axis * (r.x_hand - r.x_master) as f32;
            gizmos.sphere(Isometry3d::from_translation(hand), 0.012, Color::WHITE);
        }
        if let Some(p) = collider_face(ch.end_effector, s_axis, &colliders) {
            // Drawn 0.13 m above the face (rig frame up), joined to it by a thin line, so that
            // the obstacle it pushes on does not hide it.
            let up = root.rotation() * Vec3::Z;
            let q = p + up * 0.13;
            gizmos.line(p, q, CONTACT_COLOUR.with_alpha(0.6));
            let end = q + s_axis * (r.contact_force as f32 * s.force_scale);
            gizmos.arrow(q, end, CONTACT_COLOUR);
        }
        // Chambers, coloured by pressure.
        let net = &sys.network;
        let x = sys.positions();
        let mut port = Vec::new();
        for (i, c) in rig.cylinders.iter().enumerate() {
            let Ok(barrel) = links.get(c.barrel_entity) else {
                continue;
            };
            let [n1, n2] = net.cylinder_nodes(i);
            let stroke = c.stroke as f32;
            let xi = x[i] as f32;
            for (n, a, b) in [(n1, 0.0, xi), (n2, xi, stroke)] {
                let len = (b - a).max(1e-3);
                let local = Transform::from_xyz(0.5 * (a + b), 0.0, 0.0)
                    .with_scale(Vec3::new(len, 0.036, 0.036));
                let t = barrel.mul_transform(local);
                gizmos.cube(t, pressure_colour(sys.node_pressure(n), &s));
            }
            port.push((n1, barrel.transform_point(Vec3::ZERO)));
            port.push((n2, barrel.transform_point(Vec3::new(stroke, 0.0, 0.0))));
        }
        // Lines: a sagging curve between the two ports, coloured from end to end.
        let down = root.rotation() * Vec3::NEG_Z;
        let spec = net.spec();
        let node = |name: &str| spec.nodes.iter().position(|n| n.name == name);
        for (k, l) in spec.lines.iter().enumerate() {
            let (Some(a), Some(b)) = (node(&l.from), node(&l.to)) else {
                continue;
            };
            let (Some(pa), Some(pb)) = (
                port.iter().find(|p| p.0 == a).map(|p| p.1),
                port.iter().find(|p| p.0 == b).map(|p| p.1),
            ) else {
                continue;
            };
            let ca = pressure_colour(sys.node_pressure(a), &s);
            let cb = pressure_colour(sys.node_pressure(b), &s);
            let ctrl = 0.5 * (pa + pb) + down * (0.2 + 0.05 * k as f32);
            let pts = (0..=24).map(|i| {
                let t = i as f32 / 24.0;
                let p = pa * (1.0 - t) * (1.0 - t) + ctrl * 2.0 * t * (1.0 - t) + pb * t * t;
                (p, ca.mix(&cb, t))
            });
            gizmos.linestrip_gradient(pts);
        }
    }
}
