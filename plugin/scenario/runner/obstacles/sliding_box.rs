//! A cubic box resting on a floor with Coulomb friction, on the slave axis (`kind = "box"`).
//!
//! Parameters: `position` \[m\], the slave cylinder coordinate at which the end effector's
//! front face touches the box (finite); `mass` \[kg\] (> 0); `friction` \[-\], the box–floor
//! Coulomb coefficient (≥ 0; the floor's and the box's coefficients are averaged, both are
//! `friction`); `size` \[m\], the cube's edge length (default 0.1, > 0).
//!
//! Built as a dynamic cube (density `mass / size³`) centred on the slave axis, and a fixed
//! 10 m × 10 m floor slab whose top face is the cube's bottom face (gravity −z). Limitations:
//! the tool's contact with the box uses the box's `friction` averaged with the end effector's;
//! meant for a horizontal slave axis (the floor is horizontal, the box is turned with the
//! axis); it must not lie behind the slave's start.

use super::{FieldCheck, ObstacleKind, Site};
use crate::rig::gate;
use crate::scenario::error::ScenarioError;
use crate::scenario::runner::mesh::TriangleMesh;
use rapier3d::prelude::{
    CoefficientCombineRule, ColliderBuilder, Pose, Real, RigidBodyBuilder, Vector,
};
use serde::Deserialize;

/// A box resting on a floor with Coulomb friction (the TOML kind `box`).
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct SlidingBox {
    /// Contact position \[m\].
    pub position: f64,
    /// Box mass \[kg\] (> 0).
    pub mass: f64,
    /// Friction coefficient box–floor [-] (≥ 0).
    pub friction: f64,
    /// Edge length of the cubic box \[m\] (default 0.1).
    pub size: Option<f64>,
}

impl ObstacleKind for SlidingBox {
    fn check(&self, at: &FieldCheck<'_>) -> Result<(), ScenarioError> {
        at.gate("position", self.position, gate::position)?;
        at.gate("mass", self.mass, gate::mass)?;
        at.gate("friction", self.friction, gate::friction)?;
        if let Some(s) = self.size {
            at.gate("size", s, gate::size)?;
        }
        Ok(())
    }

    fn check_start(&self, site: &Site<'_>, _: Option<&TriangleMesh>) -> Result<(), String> {
        site.check_axis_start(self.position)
    }

    fn build(&self, site: &mut Site<'_>, _: Option<&TriangleMesh>) -> Result<(), String> {
        let s = self.size.unwrap_or(0.1) as Real;
        let face = site.face_at(self.position) as Real;
        let c = site.lateral + site.axis * (face + 0.5 * s);
        let vol = s * s * s;
        let body = site.world.insert_body(
            RigidBodyBuilder::dynamic()
                .pose(Pose::from_parts(c, site.rot))
                .can_sleep(false),
        );
        site.world.insert_collider(
            ColliderBuilder::cuboid(0.5 * s, 0.5 * s, 0.5 * s)
                .density(self.mass as Real / vol)
                .friction(self.friction as Real)
                .friction_combine_rule(CoefficientCombineRule::Average)
                .collision_groups(Site::on_floor_groups()),
            Some(body),
        );
        // Floor under the box: top face at the box's bottom (gravity is −z).
        let under = Vector::new(c.x, c.y, c.z - 0.5 * s);
        site.floor(under, self.friction, CoefficientCombineRule::Average);
        site.built.bodies.push(body);
        Ok(())
    }
}
