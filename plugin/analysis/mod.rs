//! Linear analysis of a rig (paper §4): linearisation with exact Jacobians, the cascaded
//! controller's loops, margins, the phase-margin map over `(K_p, K_s)` (Fig. 7).
//!
//! Layering: uses the pure pneumatic models and the rig / scenario descriptions; no Rapier.
//!
//! - [`lti`]: state-space models, ZOH, frequency response, margins;
//! - [`banded`]: sparse state matrices reordered into a band, for frequency evaluations;
//! - [`plant`]: the rig linearised about its equilibrium (dual numbers);
//! - [`reduce`]: large sparse plants reduced by rational Krylov projection, error checked;
//! - [`loops`]: the inner/outer loops, stiffness, bandwidth;
//! - [`margins`]: phase and gain margins of a sampled loop gain;
//! - [`map`]: the `(K_p, K_s)` phase-margin map, in parallel, and its contours located on the
//!   grid edges;
//! - [`contour`]: contour lines of any field over a parameter grid, by bisection along the grid
//!   edges and marching squares (polylines and region polygons, no plotting);
//! - [`crossing`]: the gains where a closed-loop pole crosses the stability boundary (a map
//!   row's stability from two eigenvalue decompositions);
//! - [`line_band`]: the band of distributed lines a rig leaves unset, chosen from the margins;
//! - [`export`]: JSON/CSV export (the phase-margin map's PNG is [`crate::report`]'s).
//! - [`metrics`]: the named figures of a design (stiffness, margins, bandwidth, Z-width, …) and
//!   their one evaluator, for the optimiser and the calibration;
//! - [`calibrate`]: parameters fitted to target figures by Levenberg–Marquardt.

pub mod banded;
pub mod calibrate;
mod channel;
pub mod contour;
pub mod crossing;
pub mod export;
pub mod line_band;
pub mod loops;
pub mod lti;
pub mod map;
pub mod margins;
pub mod metrics;
pub mod plant;
pub mod reduce;

pub use channel::{channel_circuit, ChannelCircuit};
pub use loops::{StiffnessLoop, Timing};
pub use plant::{Load, RigPlant};

use crate::rig::urdf::{JointKind, RigDescription};
use crate::scenario::Scenario;

/// `(a(), b())`, on two threads with the feature `parallel` (rayon's `join`), one after the
/// other without it. For independent O(n³) steps of an analysis (a model's eigenvalues and its
/// frequency response; the loaded and the held plant), each a single-threaded dense
/// decomposition.
pub fn join<A: Send, B: Send>(
    a: impl FnOnce() -> A + Send,
    b: impl FnOnce() -> B + Send,
) -> (A, B) {
    #[cfg(feature = "parallel")]
    {
        rayon::join(a, b)
    }
    #[cfg(not(feature = "parallel"))]
    {
        (a(), b())
    }
}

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

/// World-frame rotation of `link` at zero joint coordinates: the product of the joint origins'
/// `rpy` from the root (URDF fixed-axis roll-pitch-yaw, `R = R_z(y)·R_y(p)·R_x(r)`).
fn link_rotation(rig: &RigDescription, link: &str) -> nalgebra::Rotation3<f64> {
    let mut r = nalgebra::Rotation3::identity();
    let mut l = link.to_string();
    for _ in 0..=rig.joints.len() {
        let Some(up) = rig.joints.iter().find(|k| k.child == l) else {
            break;
        };
        let [ro, pi, ya] = up.origin_rpy;
        r = nalgebra::Rotation3::from_euler_angles(ro, pi, ya) * r;
        l = up.parent.clone();
    }
    r
}

/// Unit world-frame axis of joint `j` at zero joint coordinates.
fn world_axis(rig: &RigDescription, j: &crate::rig::urdf::JointInfo) -> nalgebra::Vector3<f64> {
    let [ro, pi, ya] = j.origin_rpy;
    let local = nalgebra::Vector3::new(j.axis[0], j.axis[1], j.axis[2]).normalize();
    link_rotation(rig, &j.parent) * (nalgebra::Rotation3::from_euler_angles(ro, pi, ya) * local)
}

/// Largest |cos| between two prismatic axes still counted as orthogonal: 1e-9 (1e-9 rad).
const ORTHOGONAL_COS: f64 = 1e-9;

/// Moving mass \[kg\] along the axis of the cylinder on `joint`: its rod (the joint's child
/// link) with everything the rod carries, i.e. every link below it through fixed joints and
/// through prismatic joints orthogonal to this axis (a gantry's next axis: it translates with
/// the rod along this axis and slides freely across it).
///
/// The barrel side may be fixed to the root, or carried by prismatic joints orthogonal to this
/// axis (a gantry's upper axis). For orthogonal translations the rig's mass matrix is
/// diagonal in the joint coordinates (no rotation, so no Coriolis or centrifugal terms), so each
/// axis is exactly this one-degree-of-freedom mass and the channels' loops decouple
/// mechanically. Any other chain (a revolute joint, a prismatic joint not orthogonal to this
/// one) couples the axes and is refused with a typed error, as is a rod link without a mass.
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
    let axis = world_axis(rig, j);
    let orthogonal = |k: &crate::rig::urdf::JointInfo| {
        k.kind == JointKind::Prismatic && world_axis(rig, k).dot(&axis).abs() <= ORTHOGONAL_COS
    };
    // Barrel side: every joint from the parent up to the root fixed, or prismatic across this
    // axis.
    let mut link = j.parent.clone();
    let mut depth = 0;
    while let Some(up) = rig.joints.iter().find(|k| k.child == link) {
        if up.kind != JointKind::Fixed && !orthogonal(up) {
            return Err(err(format!(
                "the barrel link `{}` moves through joint `{}`, which is not a prismatic joint \
                 orthogonal to this one: the axes are coupled, and the linear analysis needs \
                 barrels fixed to the world or carried across the axis",
                j.parent, up.name
            )));
        }
        link = up.parent.clone();
        depth += 1;
        if depth > rig.joints.len() {
            return Err(err("joint cycle".into()));
        }
    }
    // Rod side: child link and what it carries.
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
            if k.kind == JointKind::Fixed || orthogonal(k) {
                stack.push(k.child.clone());
            } else {
                return Err(err(format!(
                    "the rod carries joint `{}` ({}), which is not fixed or a prismatic joint \
                     orthogonal to this one: the axes are coupled",
                    k.name,
                    k.kind.as_str()
                )));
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
    // The channel alone (a multi-axis rig's other channels share only reservoirs with it).
    let circuit_error = |e: crate::pneumatics::CircuitError| AnalysisError::Circuit {
        file: file.clone(),
        message: e.to_string(),
    };
    // Resolved once; the channel's part is renumbered from these indices, not resolved again.
    let resolved = scenario.circuit.resolve().map_err(circuit_error)?;
    let channel = channel_circuit(
        &scenario.circuit,
        &resolved,
        &ch.master,
        &ch.slave,
        ctrl_name,
    )
    .ok_or_else(|| {
        unsupported(
            "controller",
            "it reads a sensor or drives a valve outside its channel",
        )
    })?;
    let spec = &channel.spec;
    let net = crate::pneumatics::Network::from_resolved(spec, &channel.resolved)
        .map_err(circuit_error)?;
    let ci = spec
        .controllers
        .iter()
        .position(|c| &c.name == ctrl_name)
        .ok_or_else(|| unsupported("controller", "not found in the circuit"))?;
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
