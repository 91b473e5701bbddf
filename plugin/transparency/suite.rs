//! The contact-scenario suite (in progress).
