//! The Rapier-free reference ([`crate::reference`]) of a running simulation, for the coupling
//! accuracy checks (`scenario::reference_check`, `pneumatic-teleop coupling`).

use super::{Drive, ScenarioError, Simulation, SlaveMode};

impl Simulation {
    /// The Rapier-free reference ([`crate::reference`]) of this simulation from its current
    /// state: the same network, network state, cylinder positions and velocities, rod masses
    /// (as Rapier has them), hand, drive and disturbance. The slave load is `Free` or `Held`
    /// from the scenario's slave mode; a scenario with obstacles maps its first wall to a
    /// [`crate::reference::ReferenceLoad::Wall`] of stiffness `wall_stiffness` [N/m] (other obstacles: an error).
    pub fn reference(
        &self,
        wall_stiffness: f64,
    ) -> Result<crate::reference::RigReference, ScenarioError> {
        use crate::reference::{ReferenceDrive, ReferenceLoad, RigReference};
        let cfg = &self.scenario.config;
        let ch = &self.rig.channels[self.channel];
        let sys = &self.rig.system;
        if sys.generators.iter().any(|g| g.friction.is_some()) {
            return Err(ScenarioError::Reference {
                file: self.scenario.file.clone(),
                source: Box::new(crate::reference::ReferenceError::Unsupported(
                    "seal (Coulomb/Stribeck) friction",
                )),
            });
        }
        let mass: Vec<f64> = sys
            .generators
            .iter()
            .map(|g| g.rod_mass(&self.world.bodies, &self.world.colliders))
            .collect();
        let load = match cfg.slave.mode {
            SlaveMode::Free => ReferenceLoad::Free,
            SlaveMode::Held => ReferenceLoad::Held,
            SlaveMode::Obstacles => match cfg.slave.obstacles.as_slice() {
                [o] => o.kind().reference_load(wall_stiffness),
                _ => None,
            }
            .ok_or_else(|| {
                ScenarioError::invalid(
                    &self.scenario.file,
                    "slave",
                    "the reference models a free, held or single-wall slave only".into(),
                )
            })?,
        };
        let profile = cfg.operator.profile.clone();
        let x0 = self.op.x_initial;
        let drive = match cfg.operator.drive {
            Drive::HandPosition => {
                ReferenceDrive::HandPosition(Box::new(move |t| profile.eval(t, x0)))
            }
            Drive::HandForce => ReferenceDrive::HandForce(Box::new(move |t| profile.eval(t, 0.0))),
            Drive::RodForce => ReferenceDrive::RodForce(Box::new(move |t| profile.eval(t, 0.0))),
        };
        let mut r = RigReference::new(
            sys.network.clone(),
            sys.state.clone(),
            mass,
            sys.positions().to_vec(),
            ch.master,
            ch.slave,
            self.scenario.hand.clone(),
            drive,
            load,
        )
        .map_err(|source| ScenarioError::Reference {
            file: self.scenario.file.clone(),
            source: Box::new(source),
        })?;
        r.time = self.time;
        for c in 0..r.v.len() {
            r.v[c] = sys.velocity(c);
        }
        r.hand_state = self.op.hand;
        if let Some(d) = cfg.operator.disturbance.clone() {
            r.disturbance = Some(Box::new(move |t| d.eval(t, 0.0)));
        }
        Ok(r)
    }
}
