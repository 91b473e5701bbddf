//! Linear analysis of a rig (paper §4): linearisation with exact Jacobians, the cascaded
//! controller's loops, margins, the phase-margin map over `(K_p, K_s)` (Fig. 7).
//!
//! Layering: uses the pure pneumatic models and the rig / scenario descriptions; no Rapier.
//!
//! - [`lti`]: state-space models, ZOH, frequency response, margins;
//! - [`plant`]: the rig linearised about its equilibrium (dual numbers);
//! - [`loops`]: the inner/outer loops, stiffness, bandwidth;
//! - [`map`]: the `(K_p, K_s)` phase-margin map, in parallel;
//! - [`export`]: JSON/CSV export (the phase-margin map's PNG is [`crate::report`]'s).
//! - [`calibrate`]: parameters fitted to target figures by Levenberg–Marquardt.

pub mod calibrate;
pub mod export;
pub mod loops;
pub mod lti;
pub mod map;
pub mod plant;

pub use loops::{StiffnessLoop, Timing};
pub use plant::{Load, RigPlant};

use crate::rig::urdf::{JointKind, RigDescription};
use crate::scenario::Scenario;

/// Why a rig cannot be analysed.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum AnalysisError {
    /// The circuit does not compile.
    #[error("{file}: circuit: {message}")]
    Circuit {
        /// Rig or scenario file.
        file: String,
        /// What is wrong.
        message: String,
    },
    /// A structural requirement of the analysis is not met.
    #[error("{file}: {element}: {message}")]
    Unsupported {
        /// Rig or scenario file.
        file: String,
        /// The element concerned (cylinder, joint, channel).
        element: String,
        /// What is wrong.
        message: String,
    },
}

/// Moving mass \[kg\] of the rod of the cylinder on `joint`: its child link plus every link fixed
/// to it. Errors if the barrel side is not fixed to the root, or a link has no mass.
pub fn rod_mass(rig: &RigDescription, joint: &str) -> Result<f64, AnalysisError> {
    let err = |m: String| AnalysisError::Unsupported {
        file: rig.file.clone(),
        element: format!("joint `{joint}`"),
        message: m,
    };
    let j = rig
        .joints
        .iter()
        .find(|j| j.name == joint)
        .ok_or_else(|| err("no such joint".into()))?;
    // Barrel side: every joint from the parent up to the root must be fixed.
    let mut link = j.parent.clone();
    let mut depth = 0;
    while let Some(up) = rig.joints.iter().find(|k| k.child == link) {
        if up.kind != JointKind::Fixed {
            return Err(err(format!(
                "the barrel link `{}` moves through joint `{}`: the linear analysis needs barrels \
                 fixed to the world",
                j.parent, up.name
            )));
        }
        link = up.parent.clone();
        depth += 1;
        if depth > rig.joints.len() {
            return Err(err("joint cycle".into()));
        }
    }
    // Rod side: child link and its fixed descendants.
    let mut total = 0.0;
    let mut stack = vec![j.child.clone()];
    let mut seen = 0;
    while let Some(l) = stack.pop() {
        seen += 1;
        if seen > rig.links.len() + 1 {
            return Err(err("joint cycle".into()));
        }
        let info = rig.links.iter().find(|x| x.name == l);
        match info.and_then(|i| i.mass) {
            Some(m) => total += m,
            None if l == j.child => {
                return Err(err(format!("rod link `{l}` has no <inertial><mass>")))
            }
            None => {}
        }
        for k in rig.joints.iter().filter(|k| k.parent == l) {
            if k.kind == JointKind::Fixed {
                stack.push(k.child.clone());
            }
        }
    }
    Ok(total)
}

/// The linear model of a scenario's channel about docs/model.md's equilibrium: cylinders at the
/// scenario's initial coordinates (default mid-stroke), every node at the controller's `P_eq`,
/// master held by the hand (`k_h`, `B_h` to ground), slave free.
pub fn stiffness_loop(scenario: &Scenario) -> Result<StiffnessLoop, AnalysisError> {
    let file = scenario.file.clone();
    let net =
        crate::pneumatics::Network::new(&scenario.circuit).map_err(|e| AnalysisError::Circuit {
            file: file.clone(),
            message: e.to_string(),
        })?;
    let unsupported = |element: &str, message: &str| AnalysisError::Unsupported {
        file: file.clone(),
        element: element.to_string(),
        message: message.to_string(),
    };
    let ch = match &scenario.config.channel {
        Some(n) => scenario.rig.channels.iter().find(|c| &c.name == n),
        None => scenario.rig.channels.first(),
    }
    .ok_or_else(|| unsupported("channel", "the rig has no such channel"))?;
    let ctrl_name = ch
        .controller
        .as_ref()
        .ok_or_else(|| unsupported("channel", "the channel has no controller to analyse"))?;
    let ci = scenario
        .circuit
        .controllers
        .iter()
        .position(|c| &c.name == ctrl_name)
        .ok_or_else(|| unsupported("controller", "not found in the circuit"))?;
    let spec = &scenario.circuit;
    let cyl_index = |name: &str| spec.cylinder_index(name);
    let (m, s) = (
        cyl_index(&ch.master).ok_or_else(|| unsupported("channel", "unknown master cylinder"))?,
        cyl_index(&ch.slave).ok_or_else(|| unsupported("channel", "unknown slave cylinder"))?,
    );
    let mut masses = Vec::new();
    let mut loads = Vec::new();
    let mut x0 = Vec::new();
    for (i, c) in spec.cylinders.iter().enumerate() {
        masses.push(rod_mass(&scenario.rig, &c.joint)?);
        let mid = 0.5 * c.stroke.value;
        let init = if i == m {
            scenario.config.initial_master
        } else if i == s {
            scenario.config.initial_slave
        } else {
            None
        };
        x0.push(init.unwrap_or(mid));
        loads.push(if i == m {
            Load::Spring {
                stiffness: scenario.hand.stiffness.value,
                damping: scenario.hand.damping.value,
            }
        } else if i == s {
            Load::Free
        } else {
            Load::Fixed
        });
    }
    let p_eq = net.controllers()[ci].p_eq;
    let plant = RigPlant::new(&net, &masses, &loads, &x0, p_eq);
    let l = StiffnessLoop::new(plant, ci)
        .ok_or_else(|| unsupported("controller", "position sensors must read cylinders"))?;
    if l.master != m || l.slave != s {
        return Err(unsupported(
            "controller",
            "its position sensors do not read the channel's master and slave cylinders",
        ));
    }
    Ok(l)
}
