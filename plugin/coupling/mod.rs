//! Rapier coupling: force generators on prismatic joints and contact-force sensing.
//!
//! - [`joint`]: a prismatic joint of either joint set, its bodies and binding errors;
//! - [`prismatic`]: one pneumatic cylinder as a force generator on an impulse or multibody
//!   prismatic joint (explicit pressure force + implicit gas-spring stiffness);
//! - [`system`]: a whole network coupled to its joints, stepped around Rapier's step;
//! - [`contact`]: the end effector's contact force, corrected for this Rapier's impulse bias;
//! - [`seal_friction`]: a cylinder's seal friction as an implicit Coulomb element;
//! - [`multirate`]: the rig's own world at its haptic step inside a coarser world step, with
//!   proxies of the world's colliders near the tool and the tool's momentum handed back.

pub mod contact;
pub mod joint;
pub mod multirate;
pub mod prismatic;
pub mod seal_friction;
pub mod system;

pub use contact::ContactSensor;
pub use joint::{CouplingError, PrismaticJointHandle};
pub use prismatic::{JointSample, PrismaticForceGenerator};
pub use seal_friction::SealFrictionJoint;
pub use system::{ChannelSample, CouplingScheme, PneumaticSystem};
