//! The environment the slave touches, as a linear load: a spring–damper–mass on the slave axis,
//! and the stiffness loop of a rig with it.
//!
//! # Equation
//! `Z_e = F_e/V_s = K_e/(jω) + b_e + jω·m_e` \[N·s/m\] (`F_e` the force the slave exerts on it,
//! `V_s` the slave velocity): stiffness `K_e` \[N/m\] (0 free, ∞ rigid), damping `b_e`
//! \[N·s/m\], mass `m_e` \[kg\] moving with the slave.
//!
//! # Source
//! The standard linear environment of transparency analysis (Lawrence 1993; Colgate & Brown
//! 1994); the plant it loads is [`crate::analysis::plant`] (docs/model.md).
//!
//! # Limitations
//! Linear and in persistent contact: no loss of contact, no friction (a box is not an
//! impedance), no contact compliance of the physics engine.

use crate::analysis::loops::StiffnessLoop;
use crate::analysis::plant::{Load, RigPlant};
use nalgebra::Complex;

/// A linear environment on the slave axis.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct Environment {
    /// Stiffness `K_e` [N/m]: 0 free, `f64::INFINITY` rigid.
    pub stiffness: f64,
    /// Damping `b_e` [N·s/m] (≥ 0; ignored when free or rigid).
    pub damping: f64,
    /// Mass moving with the slave `m_e` \[kg\] (≥ 0; ignored when free or rigid).
    pub mass: f64,
}

impl Environment {
    /// Free slave.
    pub const FREE: Self = Self {
        stiffness: 0.0,
        damping: 0.0,
        mass: 0.0,
    };
    /// Rigid wall (slave held).
    pub const RIGID: Self = Self {
        stiffness: f64::INFINITY,
        damping: 0.0,
        mass: 0.0,
    };

    /// A massless spring [N/m].
    pub fn spring(stiffness: f64) -> Self {
        Self {
            stiffness,
            damping: 0.0,
            mass: 0.0,
        }
    }

    /// The environment's impedance `Z_e = F_e/V_s = K_e/(jω) + b_e + jω·m_e` [N·s/m] at
    /// `freq_hz` (`F_e` the force the slave exerts on it, `V_s` the slave velocity).
    pub fn impedance(&self, freq_hz: f64) -> Complex<f64> {
        let w = 2.0 * std::f64::consts::PI * freq_hz;
        Complex::new(self.damping, w * self.mass - self.stiffness / w)
    }

    /// The environment as a load on the slave of the linear plant.
    pub fn load(&self) -> Load {
        if self.stiffness.is_infinite() {
            Load::Fixed
        } else if self.stiffness == 0.0 && self.damping == 0.0 {
            Load::Free
        } else {
            Load::Spring {
                stiffness: self.stiffness,
                damping: self.damping,
            }
        }
    }
}

/// The loop of `template` (same network, operating point and controller) with the master held
/// by `hand` and the slave touching `env` (its mass added to the slave rod's).
pub fn environment_loop(
    template: &StiffnessLoop,
    hand: Load,
    env: &Environment,
) -> Option<StiffnessLoop> {
    let p = &template.plant;
    let mut loads = p.loads.clone();
    let mut masses = p.masses.clone();
    loads[template.master] = hand;
    loads[template.slave] = env.load();
    if env.stiffness.is_finite() {
        masses[template.slave] += env.mass;
    }
    let p_eq = p.network.controllers()[template.controller].p_eq;
    let plant = RigPlant::new(&p.network, &masses, &loads, &p.x0, p_eq);
    StiffnessLoop::new(plant, template.controller)
}
