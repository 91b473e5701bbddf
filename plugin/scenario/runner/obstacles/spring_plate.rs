//! A plate on a spring–damper along the slave axis (`kind = "spring_plate"`): the environment
//! of the impedance and transparency measurements.
//!
//! Parameters: `position` \[m\], the slave cylinder coordinate at which the end effector's
//! front face touches the plate with the spring at rest (finite); `stiffness` \[N/m\] (> 0);
//! `damping` \[N·s/m\] (≥ 0, default 0); `mass` \[kg\], the plate's (default 0.1, > 0).
//!
//! Built as a dynamic plate 0.02 m thick (half-width as a wall's) on a prismatic joint along
//! the slave axis to a fixed anchor where the plate starts; the spring–damper is the joint's
//! force-based position motor (target 0, unbounded force). The spring's energy is part of the
//! run's energy balance ([`crate::scenario::energy`]). Limitations: the plate moves only along
//! the axis; it must not lie behind the slave's start.

use super::{FieldCheck, ObstacleKind, Site};
use crate::rig::gate;
use crate::scenario::error::ScenarioError;
use crate::scenario::runner::mesh::TriangleMesh;
use rapier3d::prelude::{
    ColliderBuilder, MotorModel, Pose, PrismaticJointBuilder, Real, RigidBodyBuilder, Vector,
};
use serde::Deserialize;

/// A plate on a spring–damper along the slave axis.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct SpringPlate {
    /// Contact position \[m\] (spring at rest).
    pub position: f64,
    /// Spring stiffness [N/m] (> 0).
    pub stiffness: f64,
    /// Damping [N·s/m] (≥ 0).
    #[serde(default)]
    pub damping: f64,
    /// Plate mass \[kg\] (default 0.1).
    pub mass: Option<f64>,
}

impl ObstacleKind for SpringPlate {
    fn check(&self, at: &FieldCheck<'_>) -> Result<(), ScenarioError> {
        at.gate("position", self.position, gate::position)?;
        at.gate("stiffness", self.stiffness, gate::positive)?;
        at.non_negative("damping", self.damping)?;
        if let Some(m) = self.mass {
            at.gate("mass", m, gate::mass)?;
        }
        Ok(())
    }

    fn check_start(&self, site: &Site<'_>, _: Option<&TriangleMesh>) -> Result<(), String> {
        site.check_axis_start(self.position)
    }

    fn build(&self, site: &mut Site<'_>, _: Option<&TriangleMesh>) -> Result<(), String> {
        let t: Real = 0.01;
        let lat_half = site.lat_half;
        let face = site.face_at(self.position) as Real;
        let c = site.lateral + site.axis * (face + t);
        let m = self.mass.unwrap_or(0.1) as Real;
        let pose = Pose::from_parts(c, site.rot);
        let anchor = site.world.insert_body(RigidBodyBuilder::fixed().pose(pose));
        let plate = site
            .world
            .insert_body(RigidBodyBuilder::dynamic().pose(pose).can_sleep(false));
        let vol = 2.0 * t * (2.0 * lat_half) * (2.0 * lat_half);
        site.world.insert_collider(
            ColliderBuilder::cuboid(t, lat_half, lat_half)
                .density(m / vol)
                .collision_groups(Site::obstacle_groups()),
            Some(plate),
        );
        let joint = PrismaticJointBuilder::new(Vector::X)
            .motor_model(MotorModel::ForceBased)
            .motor_position(0.0, self.stiffness as Real, self.damping as Real)
            .motor_max_force(Real::MAX)
            .build();
        site.world.impulse_joints.insert(anchor, plate, joint, true);
        site.built.bodies.push(plate);
        site.built.springs.push((anchor, plate, self.stiffness));
        Ok(())
    }
}
