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

/// Stored mechanical energy of the world \[J\], and the scale of its round-off.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct MechanicalEnergy {
    /// Kinetic energy of every dynamic body \[J\].
    pub kinetic: f64,
    /// Gravitational energy `−Σ m·g·r_com` \[J\].
    pub gravity: f64,
    /// Energy in the spring plates' springs \[J\].
    pub springs: f64,
    /// `Σ m·|g|·|r_com|` \[J\]: what single-precision positions resolve the gravitational
    /// energy against.
    pub gravity_scale: f64,
}

/// The world's [`MechanicalEnergy`]. Before the first step (`fresh`), Rapier has not yet
/// gathered the bodies' mass properties from their colliders (mass and centre of mass read
/// zero): they are gathered on copies, the world is not touched.
pub fn mechanical_energy(sim: &Simulation, fresh: bool) -> MechanicalEnergy {
    let mut e = MechanicalEnergy::default();
    // A multirate run: the rig's world without the proxies, and the obstacles' own world.
    add_bodies(&mut e, &sim.world, fresh, |h| !sim.is_proxy(h));
    if let Some(g) = &sim.game {
        add_bodies(&mut e, &g.world, fresh, |_| true);
    }
    let w = sim.obstacle_world();
    for &(anchor, plate, k) in sim.springs() {
        if let (Some(a), Some(p)) = (w.bodies.get(anchor), w.bodies.get(plate)) {
            let axis = a.rotation() * Vector::X;
            let q = (p.translation() - a.translation()).dot(axis) as f64;
            e.springs += 0.5 * k * q * q;
        }
    }
    e
}

/// Adds the kinetic and gravitational energy of `w`'s dynamic bodies that `keep` to `e`.
fn add_bodies(
    e: &mut MechanicalEnergy,
    w: &PhysicsWorld,
    fresh: bool,
    keep: impl Fn(RigidBodyHandle) -> bool,
) {
    let g = w.gravity;
    for (h, rb) in w.bodies.iter() {
        if !rb.is_dynamic() || !keep(h) {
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
        let (m, com) = (rb.mass() as f64, rb.center_of_mass());
        e.kinetic += rb.kinetic_energy() as f64;
        e.gravity -= m * g.dot(com) as f64;
        e.gravity_scale += m * (g.length() * com.length()) as f64;
    }
}

/// The running balance of one simulation.
#[derive(Clone, Debug)]
pub struct EnergyBalance {
    /// Stored energy at the start \[J\].
    e0: f64,
    /// The balance so far (terms after the last [`Self::update`], throughput, margins).
    pub report: EnergyReport,
    /// Every dynamic body's velocity after the last step (for the lag bound); `true` for a body
    /// of a multirate run's obstacle world.
    velocities: Vec<(bool, RigidBodyHandle, Vector)>,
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
        let m = mechanical_energy(sim, true);
        let gas = sim.rig.system.stored_exergy();
        let floor = f32::EPSILON as f64 * m.gravity_scale + 1e-12 * gas;
        let terms = EnergyTerms {
            kinetic_j: m.kinetic,
            gravity_j: m.gravity,
            springs_j: m.springs,
            gas_j: gas,
            ..Default::default()
        };
        let dynamic = |game: bool, w: &PhysicsWorld| -> Vec<(bool, RigidBodyHandle, Vector)> {
            w.bodies
                .iter()
                .filter(|(_, rb)| rb.is_dynamic())
                .map(|(h, rb)| (game, h, rb.linvel()))
                .collect()
        };
        let mut velocities: Vec<_> = dynamic(false, &sim.world)
            .into_iter()
            .filter(|(_, h, _)| !sim.is_proxy(*h))
            .collect();
        if let Some(g) = &sim.game {
            velocities.extend(dynamic(true, &g.world));
        }
        Self {
            e0: terms.stored(),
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

    /// Books the step just taken (module docs).
    pub fn update(&mut self, sim: &Simulation) {
        let sys = &sim.rig.system;
        let dt = sim.scenario.config.physics_step;
        let r = &mut self.report;
        for c in 0..sys.generators.len() {
            let dq = sys.end[c].q - sys.start[c].q;
            r.throughput_j += (sys.rod_force(c) * dq).abs() + (sys.rod_load(c) * dq).abs();
        }
        let h = dt / sys.substeps().max(1) as f64;
        self.lag = 0.0;
        for (game, hd, v_prev) in &mut self.velocities {
            // Each world with its own step and sub-step (a multirate run's obstacle world moves
            // once per world step).
            let (w, h, dt) = match (&sim.game, *game) {
                (Some(g), true) => {
                    let n = g.world.integration_parameters.num_solver_iterations.max(1);
                    (&g.world, g.clock.world_dt / n as f64, g.clock.world_dt)
                }
                _ => (&sim.world, h, dt),
            };
            if let Some(rb) = w.bodies.get(*hd) {
                let v = rb.linvel();
                self.lag +=
                    0.5 * h * rb.mass() as f64 * ((v - *v_prev).length() * v.length()) as f64 / dt;
                *v_prev = v;
            }
        }
        let m = mechanical_energy(sim, false);
        let t = &mut r.terms;
        t.kinetic_j = m.kinetic;
        t.gravity_j = m.gravity;
        t.springs_j = m.springs;
        t.gas_j = sys.stored_exergy();
        t.operator_j += sys.load_work();
        t.reservoirs_j = sys.exergy_delivered();
        t.dissipated_j = t.operator_j + t.reservoirs_j - (t.stored() - self.e0);
        r.tolerance_j = RELATIVE_TOLERANCE * r.throughput_j + self.floor;
        let margin = t.dissipated_j + self.lag + r.tolerance_j;
        if margin < r.margin_min_j {
            r.margin_min_j = margin;
            r.margin_min_t_s = sim.time;
        }
    }

    /// `Some((quantity, value, bound))` when the last step broke the balance: `D < −(lag + tol)`.
    pub fn check(&self) -> Option<(String, f64, String)> {
        let t = &self.report.terms;
        let d = t.dissipated_j;
        let tol = self.lag + self.report.tolerance_j;
        (d < -tol).then(|| {
            (
                "energy".into(),
                d,
                format!(
                    "dissipated energy D = W − ΔE ≥ −{tol:.3e} J (the run created {:.3e} J: \
                     operators {:.3e} J, reservoirs {:.3e} J in, stored {:+.3e} J)",
                    -d,
                    t.operator_j,
                    t.reservoirs_j,
                    t.stored() - self.e0
                ),
            )
        })
    }
}

/// Fraction of the mechanical work exchanged through the piston and operator ports that a run
/// may create before the balance calls it unbounded: 1 %. Not a physical bound — a passive rig
/// creates none — but the accuracy the product states for its forces (the transparency and
/// tracking figures are quoted to 1 %); a step that creates more has forces wrong by about
/// as much. Measured (`tests/suite/energy_balance.rs`): the shipped scenarios tested at 1 ms and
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
