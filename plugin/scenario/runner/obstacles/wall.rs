//! A fixed rigid wall across the slave axis (`kind = "wall"`).
//!
//! Parameters: `position` \[m\], the slave cylinder coordinate at which the end effector's
//! front face just touches the wall (finite).
//!
//! Built as a fixed Rapier cuboid 0.1 m thick, its face at `position`, turned with the slave
//! axis, with a half-width of twice the end effector's larger y/z half extent (at least
//! 0.1 m) and Rapier's default friction; its contact is Rapier's soft contact
//! (`contact_frequency`). The only obstacle the Rapier-free reference models (as a
//! unilateral spring). Limitations: only along the slave axis of the scenario's channel; it
//! must not lie behind the slave's start (1 µm tolerance).

use super::{FieldCheck, ObstacleKind, Site};
use crate::reference::ReferenceLoad;
use crate::scenario::error::ScenarioError;
use crate::scenario::runner::mesh::TriangleMesh;
use serde::Deserialize;

/// A fixed rigid wall on the slave axis.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Wall {
    /// Contact position \[m\].
    pub position: f64,
}

impl ObstacleKind for Wall {
    fn check(&self, at: &FieldCheck<'_>) -> Result<(), ScenarioError> {
        at.gate("position", self.position, crate::rig::gate::position)
    }

    fn check_start(&self, site: &Site<'_>, _: Option<&TriangleMesh>) -> Result<(), String> {
        site.check_axis_start(self.position)
    }

    fn build(&self, site: &mut Site<'_>, _: Option<&TriangleMesh>) -> Result<(), String> {
        let body = site.wall(site.face_at(self.position), true);
        site.built.bodies.push(body);
        Ok(())
    }

    fn reference_load(&self, wall_stiffness: f64) -> Option<ReferenceLoad> {
        Some(ReferenceLoad::Wall {
            position: self.position,
            stiffness: wall_stiffness,
            damping: 0.0,
        })
    }
}
