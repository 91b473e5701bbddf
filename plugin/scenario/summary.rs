//! Run metrics written to `summary.json`.
//!
//! Steady-state values are means over the last 10 % of the run (at least the last output row).
//! - `steady_stiffness_n_per_m = f_hand / (x_master − x_slave)` (transmission stiffness);
//! - `transparency_error = |f_hand − f_contact| / |f_contact|` (only with `|f_contact| > 0.01 N`);
//! - tracking error `x_master − x_slave`: mean absolute, RMS and maximum over the run;
//! - `operator_energy_j = Σ ½·(f_hand,i−1 + f_hand,i)·v_master,i·Δt`, the energy the operator
//!   put into the master port (the trapezoidal passivity observer of
//!   `transparency::passivity`);
//! - `gas_mass_drift_rel`: relative change of total gas mass (non-zero only through valves);
//! - `energy`: the run's energy balance ([`super::energy`]): operator work, reservoir exergy,
//!   stored energy, dissipated energy `D = W − ΔE`, and the smallest margin to its tolerance;
//! - `bounded`: every step inside the bounds of [`super::divergence`] and the energy balance
//!   closed (a diverging run stops there and `divergence` says when, what and why).

use super::trace::TraceRow;

/// Steady-state means.
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Steady {
    /// Hand force \[N\].
    pub f_hand_n: f64,
    /// Contact force \[N\].
    pub f_contact_n: f64,
    /// Master position \[m\].
    pub x_master_m: f64,
    /// Slave position \[m\].
    pub x_slave_m: f64,
    /// Master − slave \[m\].
    pub error_m: f64,
}

/// A fault of the run, as scheduled (the trace's `faults_active` column counts the active ones).
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct FaultRecord {
    /// Fault kind (`leak`, `supply_loss`, …).
    pub kind: String,
    /// Node, valve or sensor name (empty for channel-wide faults).
    pub target: String,
    /// Start \[s\].
    pub start_s: f64,
    /// End \[s\] (null: to the end of the run).
    pub end_s: Option<f64>,
}

/// Metrics of one run.
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Summary {
    /// Scenario file.
    pub scenario: String,
    /// Simulated duration \[s\].
    pub duration_s: f64,
    /// Physics step \[s\].
    pub physics_step_s: f64,
    /// Physics steps taken.
    pub steps: u64,
    /// Wall-clock time of the run \[s\].
    pub wall_time_s: f64,
    /// Simulated / wall-clock time.
    pub real_time_factor: f64,
    /// Steady-state means over the last 10 %.
    pub steady: Steady,
    /// Transmission stiffness `f_hand/(x_m − x_s)` at steady state [N/m] (null if no error).
    pub steady_stiffness_n_per_m: Option<f64>,
    /// `|f_hand − f_contact|/|f_contact|` at steady state [-] (null without contact).
    pub transparency_error: Option<f64>,
    /// Mean |x_m − x_s| \[m\].
    pub tracking_error_mean_abs_m: f64,
    /// RMS of x_m − x_s \[m\].
    pub tracking_error_rms_m: f64,
    /// Max |x_m − x_s| \[m\].
    pub tracking_error_max_m: f64,
    /// Peak contact force \[N\].
    pub peak_contact_n: f64,
    /// Time of first contact \[s\] (null if none).
    pub first_contact_s: Option<f64>,
    /// Energy into the master port \[J\] (trapezoidal `∫F_hand·dx_m`).
    pub operator_energy_j: f64,
    /// Minimum over the run of the operator energy \[J\] (passivity observer).
    pub operator_energy_min_j: f64,
    /// Lowest pressure seen \[Pa\].
    pub min_pressure_pa: f64,
    /// Highest pressure seen \[Pa\].
    pub max_pressure_pa: f64,
    /// Relative gas-mass change over the run.
    pub gas_mass_drift_rel: f64,
    /// A multi-axis run's felt and contact forces as world vectors and their transparency
    /// ([`super::vector`]; absent for a one-channel rig).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub vector: Option<super::vector::VectorSummary>,
    /// The energy balance ([`super::energy`]): what the ports delivered, what the rig holds,
    /// what it dissipated, and the smallest margin to the balance's tolerance.
    pub energy: super::energy::EnergyReport,
    /// Every step inside the physical bounds of `scenario::divergence` (values finite, joints
    /// inside their strokes, pressures and speeds bounded) and the run completed.
    pub bounded: bool,
    /// Where and why the run left those bounds and stopped (null for a healthy run).
    pub divergence: Option<super::divergence::Divergence>,
    /// Bias pressure of the channel's controller \[Pa\].
    pub p_eq_pa: Option<f64>,
    /// The scenario's faults.
    pub faults: Vec<FaultRecord>,
}

/// What the runner knows of a run beyond its trace.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct RunInfo {
    /// Scenario file.
    pub scenario: String,
    /// Physics step \[s\].
    pub physics_step_s: f64,
    /// Physics steps taken.
    pub steps: u64,
    /// Wall-clock time of the run \[s\].
    pub wall_time_s: f64,
    /// Relative gas-mass change over the run.
    pub gas_mass_drift_rel: f64,
    /// The run's energy balance.
    pub energy: super::energy::EnergyReport,
    /// Bias pressure of the channel's controller \[Pa\].
    pub p_eq_pa: Option<f64>,
    /// The scenario's faults.
    pub faults: Vec<FaultRecord>,
}

/// The summary of a run: the metrics of its trace (output period `output_dt` \[s\]) and what
/// `info` adds. The one place a [`Summary`] is built.
// Computes the summary's metrics from one trace in one pass, each a few
// lines.
pub fn summarize(rows: &[TraceRow], output_dt: f64, info: RunInfo) -> Summary {
    let duration_s = info.steps as f64 * info.physics_step_s;
    let mut s = Summary {
        scenario: info.scenario,
        duration_s,
        physics_step_s: info.physics_step_s,
        steps: info.steps,
        wall_time_s: info.wall_time_s,
        real_time_factor: if info.wall_time_s > 0.0 {
            duration_s / info.wall_time_s
        } else {
            f64::INFINITY
        },
        gas_mass_drift_rel: info.gas_mass_drift_rel,
        energy: info.energy,
        p_eq_pa: info.p_eq_pa,
        faults: info.faults,
        min_pressure_pa: f64::INFINITY,
        max_pressure_pa: f64::NEG_INFINITY,
        bounded: true,
        ..Default::default()
    };
    if rows.is_empty() {
        return s;
    }
    let n = rows.len();
    let tail = (n / 10).max(1);
    let mut st = Steady::default();
    for r in &rows[n - tail..] {
        st.f_hand_n += r.f_hand_n;
        st.f_contact_n += r.f_contact_n;
        st.x_master_m += r.x_master_m;
        st.x_slave_m += r.x_slave_m;
    }
    let k = 1.0 / tail as f64;
    st.f_hand_n *= k;
    st.f_contact_n *= k;
    st.x_master_m *= k;
    st.x_slave_m *= k;
    st.error_m = st.x_master_m - st.x_slave_m;
    s.steady_stiffness_n_per_m = (st.error_m.abs() > 1e-9).then(|| st.f_hand_n / st.error_m);
    s.transparency_error = (st.f_contact_n.abs() > 0.01)
        .then(|| (st.f_hand_n - st.f_contact_n).abs() / st.f_contact_n.abs());
    s.steady = st;
    let (mut sum_abs, mut sum_sq, mut max) = (0.0, 0.0, 0.0f64);
    let mut energy = 0.0;
    let mut emin = 0.0f64;
    let mut f_prev = rows[0].f_hand_n;
    for (i, r) in rows.iter().enumerate() {
        let e = r.x_master_m - r.x_slave_m;
        sum_abs += e.abs();
        sum_sq += e * e;
        max = max.max(e.abs());
        if r.f_contact_n.abs() > 0.01 && s.first_contact_s.is_none() {
            s.first_contact_s = Some(r.t_s);
        }
        s.peak_contact_n = s.peak_contact_n.max(r.f_contact_n.abs());
        // Trapezoidal ∫F·dx, as the passivity observer (`transparency::passivity`): the hand
        // force at each row's instant, the mean rate over the step before it.
        if i > 0 {
            energy += 0.5 * (f_prev + r.f_hand_n) * r.v_master_m_s * output_dt;
        }
        f_prev = r.f_hand_n;
        emin = emin.min(energy);
        for p in [r.p_m1_pa, r.p_m2_pa, r.p_s1_pa, r.p_s2_pa] {
            s.min_pressure_pa = s.min_pressure_pa.min(p);
            s.max_pressure_pa = s.max_pressure_pa.max(p);
            if !(p.is_finite() && p > 0.0) {
                s.bounded = false;
            }
        }
        if !r.all_finite() {
            s.bounded = false;
        }
    }
    s.tracking_error_mean_abs_m = sum_abs / n as f64;
    s.tracking_error_rms_m = (sum_sq / n as f64).sqrt();
    s.tracking_error_max_m = max;
    s.operator_energy_j = energy;
    s.operator_energy_min_j = emin;
    s
}
