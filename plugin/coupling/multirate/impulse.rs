//! The momentum a set of colliders (the tool) hands to each other collider in one Rapier step,
//! exactly as the solver applied it.
//!
//! # Equation
//! For a contact pair `(tool, other)` the momentum transferred to `other` during step `t` is
//!
//! ```text
//! J_t = Σ_m Σ_p (λ_p,t − w_p,t−1)·n_m        [N·s]
//! ```
//!
//! with `λ_p,t` the point's reported impulse (`ContactData::impulse`, accumulated over the
//! step), `w_p,t−1` its warm-start impulse as the previous step left it
//! (`ContactData::warmstart_impulse`) and `n_m` the manifold's world normal (from collider 1 to
//! collider 2; the sign flips when the tool is collider 2).
//!
//! # Source
//! Rapier 0.35's TGS-soft solver (`contact_with_coulomb_friction.rs`, `update` and
//! `writeback_impulses`): with `n` sub-steps the normal impulse starts the step at the carried
//! warm-start `w_t−1`; every sub-step's update adds the current impulse to the accumulator
//! before warm-starting with it, so the reported total is `w_t−1 + Σ_k λ_k`, while the momentum
//! the solver applied is `Σ_k λ_k`. For a steady load `λ_k = w = λ`, which is the `(n+1)/n`
//! bias [`super::super::contact`] corrects on average; this meter removes it step by step, so
//! transients (impacts, the first and last step of a contact) are exact too.
//!
//! # Limitations
//! - Normal impulses only: friction between the tool and what it touches is not metered (the
//!   shipped rigs' end effectors are frictionless: coefficient 0, combine rule `Min`).
//! - The warm start is taken per pair (`Σ w·n` at the end of the previous step); a contact
//!   point the narrow phase drops while it still carries an impulse is subtracted without having
//!   been applied. Rapier keeps a separating point, impulse-free, within the prediction distance
//!   before it drops it, so this happens only when a contact feature jumps.
//! - The angular impulse about a body's centre of mass splits `J` over the points in proportion
//!   to their reported impulses.

use rapier3d::prelude::*;

/// One metered pair after a step.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PairImpulse {
    /// The tool's collider.
    pub tool: ColliderHandle,
    /// The other collider.
    pub other: ColliderHandle,
    /// Momentum transferred to `other` during the step, world frame \[N·s\].
    pub impulse: Vector,
    /// Impulse-weighted contact point of the step, world frame \[m\] (on `other`'s surface).
    pub point: Vector,
}

/// Meters the momentum the tool's colliders transfer to every other collider, step by step
/// (module docs). Call [`ImpulseMeter::after_step`] after every Rapier step of the world.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ImpulseMeter {
    /// The tool's colliders.
    pub tool: Vec<ColliderHandle>,
    /// Warm starts `Σ w·n` per pair left by the last step.
    warm: Vec<((ColliderHandle, ColliderHandle), Vector)>,
    next_warm: Vec<((ColliderHandle, ColliderHandle), Vector)>,
    /// The pairs of the last step.
    pairs: Vec<PairImpulse>,
}

impl ImpulseMeter {
    /// A meter for the tool made of `tool`'s colliders (each counted once: channels of a
    /// multi-axis rig share their end effector).
    pub fn new(mut tool: Vec<ColliderHandle>) -> Self {
        let mut seen = Vec::with_capacity(tool.len());
        tool.retain(|c| {
            let new = !seen.contains(c);
            seen.push(*c);
            new
        });
        Self {
            tool,
            ..Default::default()
        }
    }

    /// The pairs metered in the last step (those with a solver contact).
    pub fn pairs(&self) -> &[PairImpulse] {
        &self.pairs
    }

    /// Total momentum \[N·s\] the tool transferred to everything in the last step.
    pub fn total(&self) -> Vector {
        self.pairs.iter().map(|p| p.impulse).sum()
    }

    /// Mean force \[N\] (world frame) the tool colliders `of` exerted on everything else during
    /// the last step of `dt` \[s\]: their pairs' momentum over `dt` (exact where the steady-load
    /// correction of [`crate::coupling::contact`] is not: impacts, first and last steps).
    pub fn force_of(&self, of: &[ColliderHandle], dt: f64) -> Vector {
        let j: Vector = self
            .pairs
            .iter()
            .filter(|p| of.contains(&p.tool))
            .map(|p| p.impulse)
            .sum();
        j / dt as Real
    }

    /// Reads the step just taken from `narrow_phase` (whose colliders are `colliders`).
    pub fn after_step(&mut self, narrow_phase: &NarrowPhase, colliders: &ColliderSet) {
        self.pairs.clear();
        self.next_warm.clear();
        for (i, &c) in self.tool.iter().enumerate() {
            if self.tool[..i].contains(&c) {
                continue; // listed twice
            }
            for pair in narrow_phase.contact_pairs_with(c) {
                let tool_first = self.tool.contains(&pair.collider1);
                if tool_first == self.tool.contains(&pair.collider2) {
                    continue; // internal to the tool
                }
                let (tool, other) = if tool_first {
                    (pair.collider1, pair.collider2)
                } else {
                    (pair.collider2, pair.collider1)
                };
                if tool != c {
                    continue; // each pair once, from its tool collider
                }
                let sign: Real = if tool_first { 1.0 } else { -1.0 };
                let mut reported = Vector::ZERO;
                let mut warm = Vector::ZERO;
                let mut weight: Real = 0.0;
                let mut point = Vector::ZERO;
                let mut any = false;
                for m in pair.solver_manifolds() {
                    let n = m.data.normal * sign;
                    // Contact points on `other`'s side, world frame.
                    let other_first = !tool_first;
                    let co = colliders.get(other);
                    for p in &m.points {
                        any = true;
                        reported += n * p.data.impulse;
                        warm += n * p.data.warmstart_impulse;
                        let local = if other_first { p.local_p1 } else { p.local_p2 };
                        let sub = if other_first {
                            m.subshape_pos1()
                        } else {
                            m.subshape_pos2()
                        };
                        let local = sub.map_or(local, |s| s.transform_point(local));
                        let world = co.map_or(local, |co| co.position().transform_point(local));
                        let wgt = p.data.impulse.abs();
                        point += world * wgt;
                        weight += wgt;
                    }
                }
                let key = (tool, other);
                self.next_warm.push((key, warm));
                if !any {
                    continue;
                }
                let before = self
                    .warm
                    .iter()
                    .find(|(k, _)| *k == key)
                    .map_or(Vector::ZERO, |(_, w)| *w);
                self.pairs.push(PairImpulse {
                    tool,
                    other,
                    impulse: reported - before,
                    point: if weight > 0.0 { point / weight } else { point },
                });
            }
        }
        std::mem::swap(&mut self.warm, &mut self.next_warm);
    }
}
