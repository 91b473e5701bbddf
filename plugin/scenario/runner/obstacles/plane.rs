//! A fixed half-space in world coordinates, a wall at any angle (`kind = "plane"`; for
//! multi-axis rigs).
//!
//! Parameters: `point` \[m\], a point of the boundary plane (world frame); `normal` \[-\], the
//! outward normal (any non-zero length, normalised), pointing out of the solid towards the
//! tool; `friction` \[-\], the Coulomb coefficient of the contact (default 0: frictionless, the
//! contact force is along the normal; the plane's coefficient is the contact's, not averaged
//! with the end effector's).
//!
//! Unlike the axis obstacles it is not placed along the slave axis: every channel's end
//! effector can touch it. At t = 0 every corner of the end effector's bounding box must lie on
//! the outer side (1 µm tolerance). Limitations: infinite in extent; fixed.

use super::{vector, FieldCheck, ObstacleKind, Site};
use crate::rig::gate;
use crate::scenario::error::ScenarioError;
use crate::scenario::runner::mesh::TriangleMesh;
use rapier3d::prelude::{Pose, SharedShape, Vector};
use serde::Deserialize;

/// A fixed half-space in world coordinates.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Plane {
    /// A point of the boundary plane, world frame \[m\].
    pub point: [f64; 3],
    /// Outward normal, world frame \[-\].
    pub normal: [f64; 3],
    /// Coulomb friction coefficient of the contact \[-\] (default 0: frictionless, the
    /// contact force is along the normal).
    pub friction: Option<f64>,
}

impl Plane {
    /// Unit vector along the normal (checked non-zero by the scenario loader).
    fn unit_normal(&self) -> Vector {
        vector(&self.normal).normalize()
    }
}

impl ObstacleKind for Plane {
    fn check(&self, at: &FieldCheck<'_>) -> Result<(), ScenarioError> {
        at.each("point", &self.point, gate::position)?;
        at.each("normal", &self.normal, gate::scalar)?;
        let len = self.normal.iter().map(|v| v * v).sum::<f64>().sqrt();
        if len <= 1e-12 {
            return Err(at.invalid("normal", "the normal must not be zero".into()));
        }
        at.friction(self.friction)
    }

    fn check_start(&self, site: &Site<'_>, _: Option<&TriangleMesh>) -> Result<(), String> {
        // Every corner of the end effector's box on the outer side.
        let n = self.unit_normal();
        let p0 = vector(&self.point);
        let depth = super::ee_corners(site.world, site.ch)
            .ok_or("the end effector has no collider")?
            .iter()
            .map(|c| (*c - p0).dot(n) as f64)
            .fold(f64::INFINITY, f64::min);
        if depth < -1e-6 {
            return Err(format!(
                "obstacles[{}] (plane) cuts the end effector at t = 0: its deepest corner is \
                 {:.6} m inside (move `point` along the normal, or check the normal's sign: it \
                 points towards the tool)",
                site.index, -depth
            ));
        }
        Ok(())
    }

    fn build(&self, site: &mut Site<'_>, _: Option<&TriangleMesh>) -> Result<(), String> {
        let pose = Pose::from_translation(vector(&self.point));
        let shape = SharedShape::halfspace(self.unit_normal());
        site.fixed_solid(pose, shape, self.friction);
        Ok(())
    }
}
