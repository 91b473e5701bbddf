//! A box in world coordinates (`kind = "cuboid"`), fixed or free on a floor.
//!
//! Parameters: `centre` \[m\] (world frame, finite); `half_extents` \[m\] along the box's own
//! axes, each > 0; `yaw_deg` \[°\], its rotation about world z (default 0); `friction` \[-\], the
//! Coulomb coefficient of the tool's contact (default 0, ≥ 0); `mass` \[kg\] (> 0): with it the
//! box is a free body resting on a fixed floor under it (gravity −z) that the tool can push
//! across the floor, without it the box is fixed and has no floor; `floor_friction` \[-\], the
//! box–floor coefficient (only with `mass`; default 0.5; ≥ `friction`, since the contact solver
//! would use the larger of the two for the floor).
//!
//! At t = 0 the box must not intersect the end effector. Limitations: the floor is a 10 m ×
//! 10 m slab under the box's initial bottom face; only a rotation about z.

use super::{vector, FieldCheck, ObstacleKind, Site};
use crate::rig::gate;
use crate::scenario::error::ScenarioError;
use crate::scenario::runner::mesh::TriangleMesh;
use rapier3d::prelude::{
    CoefficientCombineRule, ColliderBuilder, Pose, Real, RigidBodyBuilder, Rotation, SharedShape,
    Vector,
};
use serde::Deserialize;

/// A box in world coordinates: centre `centre` \[m\], half extents `half_extents` \[m\]
/// along its own axes, turned by `yaw_deg` \[°\] about world z (default 0). Fixed, or with a
/// `mass` a free body resting on a fixed floor under it (gravity −z), which the tool can
/// push across the floor.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Cuboid {
    /// Centre, world frame \[m\].
    pub centre: [f64; 3],
    /// Half extents along the box's axes \[m\], each > 0.
    pub half_extents: [f64; 3],
    /// Rotation about world z \[°\].
    pub yaw_deg: Option<f64>,
    /// Coulomb friction coefficient of the tool's contact \[-\] (default 0).
    pub friction: Option<f64>,
    /// Mass \[kg\] (> 0): the box is free, on a floor (default: fixed box, no floor).
    pub mass: Option<f64>,
    /// Coulomb friction coefficient box–floor \[-\] (≥ `friction`; default 0.5; only with
    /// `mass`).
    pub floor_friction: Option<f64>,
}

impl Cuboid {
    /// Pose and shape at the start.
    fn solid(&self) -> (Pose, SharedShape) {
        let h = &self.half_extents;
        let rot = Rotation::from_rotation_z(self.yaw_deg.unwrap_or(0.0).to_radians() as Real);
        (
            Pose::from_parts(vector(&self.centre), rot),
            SharedShape::cuboid(h[0] as Real, h[1] as Real, h[2] as Real),
        )
    }

    /// A free box on a floor: its collider's coefficient (rule Min) is the tool contact's; the
    /// floor's (rule Max, which takes precedence) makes the box–floor contact
    /// max(friction, floor_friction) = floor_friction (checked ≥ friction).
    fn build_free(&self, site: &mut Site<'_>, mass: f64) {
        let (pose, shape) = self.solid();
        let (centre, half_extents) = (&self.centre, &self.half_extents);
        let vol = 8.0 * half_extents.iter().product::<f64>();
        let body = site
            .world
            .insert_body(RigidBodyBuilder::dynamic().pose(pose).can_sleep(false));
        site.world.insert_collider(
            ColliderBuilder::new(shape)
                .density((mass / vol) as Real)
                .friction(self.friction.unwrap_or(0.0) as Real)
                .friction_combine_rule(CoefficientCombineRule::Min)
                .collision_groups(Site::on_floor_groups()),
            Some(body),
        );
        let top = (centre[2] - half_extents[2]) as Real;
        let under = Vector::new(centre[0] as Real, centre[1] as Real, top);
        let mu = self.floor_friction.unwrap_or(0.5);
        site.floor(under, mu, CoefficientCombineRule::Max);
        site.built.bodies.push(body);
    }
}

impl ObstacleKind for Cuboid {
    fn check(&self, at: &FieldCheck<'_>) -> Result<(), ScenarioError> {
        at.each("centre", &self.centre, gate::position)?;
        at.each("half_extents", &self.half_extents, gate::size)?;
        if let Some(y) = self.yaw_deg {
            at.gate("yaw_deg", y, gate::angle_deg)?;
        }
        at.friction(self.friction)?;
        if let Some(m) = self.mass {
            at.gate("mass", m, gate::mass)?;
        }
        match (self.mass, self.floor_friction) {
            (None, Some(_)) => Err(at.invalid(
                "floor_friction",
                "needs `mass` (a fixed box has no floor)".into(),
            )),
            (Some(_), mu) => {
                let mu = mu.unwrap_or(0.5);
                at.gate("floor_friction", mu, gate::friction)?;
                let tool = self.friction.unwrap_or(0.0);
                if mu < tool {
                    return Err(at.invalid(
                        "floor_friction",
                        format!(
                            "{mu} is below the tool contact's friction {tool}: the contact \
                             solver would use the larger for the floor"
                        ),
                    ));
                }
                Ok(())
            }
            (None, None) => Ok(()),
        }
    }

    fn check_start(&self, site: &Site<'_>, _: Option<&TriangleMesh>) -> Result<(), String> {
        let (pose, shape) = self.solid();
        site.check_solid_start(&pose, &*shape)
    }

    fn build(&self, site: &mut Site<'_>, _: Option<&TriangleMesh>) -> Result<(), String> {
        if let Some(mass) = self.mass {
            self.build_free(site, mass);
        } else {
            let (pose, shape) = self.solid();
            site.fixed_solid(pose, shape, self.friction);
        }
        Ok(())
    }
}
