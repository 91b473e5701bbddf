//! Rapier coupling.
