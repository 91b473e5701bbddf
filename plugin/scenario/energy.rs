//! The run's energy balance (issue 14): what the ports delivered, what the rig holds, and the
//! difference, which every passive element can only have dissipated.
//!
//! # The balance
//! The rig's stored energy is
//! ```text
//! E = Σ_bodies (½·m·|v|² + ½·ωᵀ·I·ω − m·g·r_com)  +  Σ_springs ½·k·q²  +  X_gas        [J]
//! ```
//! over every dynamic body of the world (rods, links, boxes, plates), the spring plates' springs,
//! and the gas's exergy `X_gas` against the ambient `(P_0, T_0)` with the lines' column kinetic
//! energy ([`crate::pneumatics::exergy`]). The ports deliver
//! ```text
//! W = Σ_steps Σ_c F_c·Δp_c  +  ∫ Σ_r ψ_r·ṁ_r dt                                           [J]
//! ```
//! the operators' loads on the master rods (each constant over Rapier's sub-steps, times its
//! anchor's displacement: exact for the applied force) and the reservoirs' flow exergy
//! `ψ_r = R·T_0·ln(P_r/P_0)`, integrated with the network's RK4 weights. Valves, lines, seal
//! friction, the joint damper, wall heat, contacts and end stops all dissipate, so
//! ```text
//! D(t) = W(t) − (E(t) − E(0)) ≥ 0
//! ```
//! is the energy the run has dissipated. A step that creates energy — an unstable or
//! inconsistent integration — drives `D` below zero; a clean run keeps `D ≥ −tol`.
//!
//! # The tolerance
//! What a correct run can show below zero comes from the discretisation, not the physics:
//! - Rapier's symplectic Euler reports velocities half a sub-step `h` late, so the kinetic
//!   energy it shows differs from the one that goes with the positions by up to
//!   `(h/2)·|F·v|` per body, `F = m·Δv/Δt` the body's net force over the step: the bound
//!   `(h/2)·Σ m·|Δv|·|v|/Δt` (not accumulating: it is the lag, not a drift);
//! - the coupling hands the gas force to Rapier as a predicted force plus an implicit spring
//!   while the network integrates the gas along the straight piston path (`coupling::system`);
//!   their works differ by the scheme's force error times the displacement, second order in
//!   `Δt` (docs/coupling.md). That difference is bounded here by
//!   `c·(Δt/T_min)²` of the mechanical work exchanged through the pistons and operator ports,
//!   `∫ (|F_gas·v| + |F_op·v|) dt`, with the scheme's measured constant (see `TOLERANCE_*`).
//!
//! # Limitations
//! Forces added by game code outside [`crate::coupling::PneumaticSystem::add_rod_load`] and
//! moving (kinematic) bodies are not ports here; the balance is kept by the headless runner.

use super::runner::Simulation;
use rapier3d::prelude::*;

/// The terms of the balance at one instant (module docs), all \[J\].
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct EnergyTerms {
    /// Kinetic energy of every dynamic body \[J\].
    pub kinetic_j: f64,
    /// Gravitational potential energy `−Σ m·g·r_com` \[J\].
    pub gravity_j: f64,
    /// Energy in the spring plates' springs \[J\].
    pub springs_j: f64,
    /// Exergy of the gas and its line columns \[J\].
    pub gas_j: f64,
    /// Work of the operators' loads since the start \[J\].
    pub operator_j: f64,
    /// Exergy delivered by the reservoirs since the start \[J\].
    pub reservoirs_j: f64,
    /// Dissipated since the start, `W − ΔE` \[J\].
    pub dissipated_j: f64,
}

impl EnergyTerms {
    /// Stored energy `E` \[J\].
    pub fn stored(&self) -> f64 {
        self.kinetic_j + self.gravity_j + self.springs_j + self.gas_j
    }
}

/// Stored mechanical energy of the world: `(kinetic, gravitational, springs)` \[J\]. Before the
/// first step (`fresh`), Rapier has not yet gathered the bodies' mass properties from their
/// colliders (mass and centre of mass read zero): they are gathered on copies, the world is not
/// touched.
pub fn mechanical_energy(sim: &Simulation, fresh: bool) -> (f64, f64, f64) {
    let w = &sim.world;
    let g = w.gravity;
    let (mut kin, mut grav) = (0.0, 0.0);
    for (_, rb) in w.bodies.iter() {
        if !rb.is_dynamic() {
            continue;
        }
        let copy;
        let rb = if fresh {
            let mut c = rb.clone();
            c.recompute_mass_properties_from_colliders(&w.colliders);
            copy = c;
            &copy
        } else {
            rb
        };
        kin += rb.kinetic_energy() as f64;
        let com = rb.center_of_mass();
        grav -= rb.mass() as f64 * g.dot(com) as f64;
    }
    let mut springs = 0.0;
    for &(anchor, plate, k) in sim.springs() {
        if let (Some(a), Some(p)) = (w.bodies.get(anchor), w.bodies.get(plate)) {
            let axis = a.rotation() * Vector::X;
            let q = (p.translation() - a.translation()).dot(axis) as f64;
            springs += 0.5 * k * q * q;
        }
    }
    (kin, grav, springs)
}

/// The running balance of one simulation.
#[derive(Clone, Debug)]
pub struct EnergyBalance {
    e0: f64,
    operator: f64,
    /// The terms after the last [`Self::update`].
    pub terms: EnergyTerms,
    /// Mechanical work exchanged through the pistons and operator ports, `∫ (|F_gas·v| +
    /// |F_op·v|) dt` \[J\].
    pub throughput_j: f64,
    /// The report so far.
    pub report: EnergyReport,
    velocities: Vec<(RigidBodyHandle, Vector)>,
    /// Round-off floor \[J\]: single-precision positions in the gravitational energy
    /// (`2⁻²³·Σ m·|g|·|r_com|`) and double-precision sums of the gas exergy (`1e-12·X_gas`).
    floor: f64,
    /// The last step's lag bound \[J\].
    lag: f64,
}

impl EnergyBalance {
    /// Starts the balance at the simulation's present state (switches on the network's exergy
    /// tracking).
    pub fn new(sim: &mut Simulation) -> Self {
        sim.rig.system.track_exergy(true);
        let (k, g, s) = mechanical_energy(sim, true);
        let gas = sim.rig.system.stored_exergy();
        let gmag = sim.world.gravity.length() as f64;
        let mut scale = 0.0;
        for (_, rb) in sim.world.bodies.iter().filter(|(_, rb)| rb.is_dynamic()) {
            let mut c = rb.clone();
            c.recompute_mass_properties_from_colliders(&sim.world.colliders);
            scale += c.mass() as f64 * gmag * c.center_of_mass().length() as f64;
        }
        let floor = f32::EPSILON as f64 * scale + 1e-12 * gas;
        let terms = EnergyTerms {
            kinetic_j: k,
            gravity_j: g,
            springs_j: s,
            gas_j: gas,
            ..Default::default()
        };
        let velocities = sim
            .world
            .bodies
            .iter()
            .filter(|(_, rb)| rb.is_dynamic())
            .map(|(h, rb)| (h, rb.linvel()))
            .collect();
        Self {
            e0: terms.stored(),
            operator: 0.0,
            terms,
            throughput_j: 0.0,
            report: EnergyReport {
                terms,
                margin_min_j: floor,
                tolerance_j: floor,
                ..Default::default()
            },
            velocities,
            floor,
            lag: 0.0,
        }
    }

    /// Books the step just taken; returns the lag bound \[J\] of this step (module docs).
    pub fn update(&mut self, sim: &Simulation) -> f64 {
        let sys = &sim.rig.system;
        let dt = sim.scenario.config.physics_step;
        self.operator += sys.load_work();
        for c in 0..sys.generators.len() {
            let dq = sys.end[c].q - sys.start[c].q;
            self.throughput_j += (sys.rod_force(c) * dq).abs() + (sys.rod_load(c) * dq).abs();
        }
        let h = dt / sys.substeps().max(1) as f64;
        let mut lag = 0.0;
        for (hd, v_prev) in &mut self.velocities {
            if let Some(rb) = sim.world.bodies.get(*hd) {
                let v = rb.linvel();
                lag +=
                    0.5 * h * rb.mass() as f64 * ((v - *v_prev).length() * v.length()) as f64 / dt;
                *v_prev = v;
            }
        }
        let (k, g, s) = mechanical_energy(sim, false);
        let t = &mut self.terms;
        t.kinetic_j = k;
        t.gravity_j = g;
        t.springs_j = s;
        t.gas_j = sys.stored_exergy();
        t.operator_j = self.operator;
        t.reservoirs_j = sys.exergy_delivered();
        t.dissipated_j = t.operator_j + t.reservoirs_j - (t.stored() - self.e0);
        let d = t.dissipated_j;
        let t = *t;
        let margin = d + lag + self.tolerance();
        if margin < self.report.margin_min_j {
            self.report.margin_min_j = margin;
            self.report.margin_min_t_s = sim.time;
        }
        self.report.terms = t;
        self.report.throughput_j = self.throughput_j;
        self.report.tolerance_j = self.tolerance();
        self.lag = lag;
        lag
    }

    /// The part of the tolerance that does not depend on the step's lag \[J\]:
    /// [`RELATIVE_TOLERANCE`] of the throughput plus the round-off floor.
    pub fn tolerance(&self) -> f64 {
        RELATIVE_TOLERANCE * self.throughput_j + self.floor
    }

    /// `Some((quantity, value, bound))` when the last step broke the balance: `D < −(lag + tol)`.
    pub fn check(&self) -> Option<(String, f64, String)> {
        let d = self.terms.dissipated_j;
        let tol = self.lag + self.tolerance();
        (d < -tol).then(|| {
            (
                "energy".into(),
                d,
                format!(
                    "dissipated energy D = W − ΔE ≥ −{tol:.3e} J (the run created {:.3e} J: \
                     operators {:.3e} J, reservoirs {:.3e} J in, stored {:+.3e} J)",
                    -d,
                    self.terms.operator_j,
                    self.terms.reservoirs_j,
                    self.terms.stored() - self.e0
                ),
            )
        })
    }
}

/// Fraction of the mechanical work exchanged through the piston and operator ports that a run
/// may create before the balance calls it unbounded: 1 %. Not a physical bound — a passive rig
/// creates none — but the accuracy the product states for its forces (the transparency and
/// tracking figures are quoted to 1 %); a step that creates more has forces wrong by about
/// as much. Measured (`tests/energy_balance.rs`): the shipped scenarios tested at 1 ms and
/// 1/60 s keep `D + lag ≥ 0` at every step, without using this allowance; the passive held
/// ramp at 30 ms created 13.5 J, 32 % of its 43 J throughput, before the balance stopped it.
pub const RELATIVE_TOLERANCE: f64 = 0.01;

/// The balance as `summary.json` reports it.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct EnergyReport {
    /// The terms at the end of the run.
    pub terms: EnergyTerms,
    /// Mechanical work exchanged through the piston and operator ports, `∫ (|F_gas·v| +
    /// |F_op·v|) dt` \[J\].
    pub throughput_j: f64,
    /// The tolerance at the end of the run, without the step's lag bound \[J\].
    pub tolerance_j: f64,
    /// Smallest `D + lag + tolerance` over the run \[J\] (negative: the run broke the balance).
    pub margin_min_j: f64,
    /// When that smallest margin occurred \[s\].
    pub margin_min_t_s: f64,
}
