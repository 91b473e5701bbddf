//! A fixed sphere in world coordinates (`kind = "sphere"`).
//!
//! Parameters: `centre` \[m\] (world frame, finite); `radius` \[m\], > 0; `friction` \[-\], the
//! Coulomb coefficient of the contact (default 0, ≥ 0; the contact's, not averaged with the
//! end effector's).
//!
//! At t = 0 the sphere must not intersect the end effector. Limitations: fixed only.

use super::{vector, FieldCheck, ObstacleKind, Site};
use crate::rig::gate;
use crate::scenario::error::ScenarioError;
use crate::scenario::runner::mesh::TriangleMesh;
use rapier3d::prelude::{Pose, Real, SharedShape};
use serde::Deserialize;

/// A fixed sphere in world coordinates.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Sphere {
    /// Centre, world frame \[m\].
    pub centre: [f64; 3],
    /// Radius \[m\], > 0.
    pub radius: f64,
    /// Coulomb friction coefficient \[-\] (default 0).
    pub friction: Option<f64>,
}

impl Sphere {
    /// Pose and shape.
    fn solid(&self) -> (Pose, SharedShape) {
        (
            Pose::from_translation(vector(&self.centre)),
            SharedShape::ball(self.radius as Real),
        )
    }
}

impl ObstacleKind for Sphere {
    fn check(&self, at: &FieldCheck<'_>) -> Result<(), ScenarioError> {
        at.each("centre", &self.centre, gate::position)?;
        at.gate("radius", self.radius, gate::size)?;
        at.friction(self.friction)
    }

    fn check_start(&self, site: &Site<'_>, _: Option<&TriangleMesh>) -> Result<(), String> {
        let (pose, shape) = self.solid();
        site.check_solid_start(&pose, &*shape)
    }

    fn build(&self, site: &mut Site<'_>, _: Option<&TriangleMesh>) -> Result<(), String> {
        let (pose, shape) = self.solid();
        site.fixed_solid(pose, shape, self.friction);
        Ok(())
    }
}
