//! Rig loading.
