//! Run metrics written to `summary.json`.
//!
//! Every metric is computed from every physics step as the run goes ([`SummaryAccumulator`]),
//! never from the output rows: a run's summary does not depend on its `output_period`. "Rows"
//! below are the state at t = 0 and after each physics step (`steps + 1` of them).
//!
//! Steady-state values are means over the rows of the last 10 % of the scheduled run (at least
//! the last row); a run that stopped before that window (a divergence) has its last row's
//! values, one that stopped inside it the mean of the window's rows so far.
//! - `steady_stiffness_n_per_m = f_hand / (x_master − x_slave)` (transmission stiffness);
//! - `transparency_error = |f_hand − f_contact| / |f_contact|` (only with `|f_contact| > 0.01 N`);
//! - tracking error `x_master − x_slave`: mean absolute, RMS and maximum over every row;
//! - peak contact force and time of first contact (`|f_contact| > 0.01 N`) over every row;
//! - `operator_energy_j = Σ ½·(f_hand,i−1 + f_hand,i)·v_master,i·Δt` over every physics step
//!   `Δt`, the energy the operator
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
    /// Steady-state means over the last 10 % of the steps (module docs).
    pub steady: Steady,
    /// Transmission stiffness `f_hand/(x_m − x_s)` at steady state [N/m] (null if no error).
    pub steady_stiffness_n_per_m: Option<f64>,
    /// `|f_hand − f_contact|/|f_contact|` at steady state [-] (null without contact).
    pub transparency_error: Option<f64>,
    /// Mean |x_m − x_s| over every physics step (and t = 0) \[m\].
    pub tracking_error_mean_abs_m: f64,
    /// RMS of x_m − x_s over every physics step (and t = 0) \[m\].
    pub tracking_error_rms_m: f64,
    /// Max |x_m − x_s| over every physics step \[m\].
    pub tracking_error_max_m: f64,
    /// Peak |contact force| over every physics step \[N\].
    pub peak_contact_n: f64,
    /// Time of the first row (t = 0 or a physics step's end) with |contact force| > 0.01 N \[s\]
    /// (null if none).
    pub first_contact_s: Option<f64>,
    /// Energy into the master port \[J\] (trapezoidal `∫F_hand·dx_m` over every physics step).
    pub operator_energy_j: f64,
    /// Minimum over the physics steps of the operator energy \[J\] (passivity observer).
    pub operator_energy_min_j: f64,
    /// Lowest pressure seen at the end of any physics step \[Pa\].
    pub min_pressure_pa: f64,
    /// Highest pressure seen at the end of any physics step \[Pa\].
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

/// What the runner knows of a run beyond its rows.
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

/// Rows from the first of the last 10 % of `rows` rows of a run (at least the last one): the
/// steady window's first row index and its length.
pub fn steady_window(rows: u64) -> (u64, u64) {
    let tail = (rows / 10).max(1);
    (rows - tail, tail)
}

/// A run's metrics, updated with every row (the state at t = 0, then after every physics step)
/// as the run goes: memory independent of the run's length. [`Self::finish`] gives the
/// [`Summary`]; the definitions are the module docs'.
#[derive(Clone, Debug)]
pub struct SummaryAccumulator {
    /// Physics step \[s\].
    dt: f64,
    /// Index of the first row of the steady window and the window's scheduled length.
    window: (u64, u64),
    /// Rows seen.
    rows: u64,
    /// Sums over the steady window's rows seen (its `error_m` unused) and their count.
    steady: Steady,
    steady_rows: u64,
    /// The last row seen.
    last: TraceRow,
    sum_abs: f64,
    sum_sq: f64,
    max_abs: f64,
    peak_contact: f64,
    first_contact: Option<f64>,
    energy: f64,
    energy_min: f64,
    p_min: f64,
    p_max: f64,
    bounded: bool,
}

impl SummaryAccumulator {
    /// An empty accumulator for a run of physics step `dt` \[s\] scheduled for `rows` rows
    /// (`steps + 1`: t = 0 and every step).
    pub fn new(dt: f64, rows: u64) -> Self {
        Self {
            dt,
            window: steady_window(rows),
            rows: 0,
            steady: Steady::default(),
            steady_rows: 0,
            last: TraceRow::default(),
            sum_abs: 0.0,
            sum_sq: 0.0,
            max_abs: 0.0,
            peak_contact: 0.0,
            first_contact: None,
            energy: 0.0,
            energy_min: 0.0,
            p_min: f64::INFINITY,
            p_max: f64::NEG_INFINITY,
            bounded: true,
        }
    }

    /// Adds the next row.
    pub fn push(&mut self, r: &TraceRow) {
        if self.rows >= self.window.0 {
            let st = &mut self.steady;
            st.f_hand_n += r.f_hand_n;
            st.f_contact_n += r.f_contact_n;
            st.x_master_m += r.x_master_m;
            st.x_slave_m += r.x_slave_m;
            self.steady_rows += 1;
        }
        let e = r.x_master_m - r.x_slave_m;
        self.sum_abs += e.abs();
        self.sum_sq += e * e;
        self.max_abs = self.max_abs.max(e.abs());
        if r.f_contact_n.abs() > 0.01 && self.first_contact.is_none() {
            self.first_contact = Some(r.t_s);
        }
        self.peak_contact = self.peak_contact.max(r.f_contact_n.abs());
        // Trapezoidal ∫F·dx, as the passivity observer (`transparency::passivity`): the hand
        // force at each step's end, the mean rate over the step.
        if self.rows > 0 {
            self.energy += 0.5 * (self.last.f_hand_n + r.f_hand_n) * r.v_master_m_s * self.dt;
        }
        self.energy_min = self.energy_min.min(self.energy);
        for p in [r.p_m1_pa, r.p_m2_pa, r.p_s1_pa, r.p_s2_pa] {
            self.p_min = self.p_min.min(p);
            self.p_max = self.p_max.max(p);
            if !(p.is_finite() && p > 0.0) {
                self.bounded = false;
            }
        }
        if !r.all_finite() {
            self.bounded = false;
        }
        self.last = *r;
        self.rows += 1;
    }

    /// The steady means (module docs).
    fn steady(&self) -> Steady {
        let (mut st, n) = if self.steady_rows == 0 {
            let r = &self.last;
            let st = Steady {
                f_hand_n: r.f_hand_n,
                f_contact_n: r.f_contact_n,
                x_master_m: r.x_master_m,
                x_slave_m: r.x_slave_m,
                error_m: 0.0,
            };
            (st, 1)
        } else {
            (self.steady.clone(), self.steady_rows)
        };
        let k = 1.0 / n as f64;
        st.f_hand_n *= k;
        st.f_contact_n *= k;
        st.x_master_m *= k;
        st.x_slave_m *= k;
        st.error_m = st.x_master_m - st.x_slave_m;
        st
    }

    /// The summary of the rows seen and what `info` adds. The one place a [`Summary`] is
    /// built.
    pub fn finish(&self, info: RunInfo) -> Summary {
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
            min_pressure_pa: self.p_min,
            max_pressure_pa: self.p_max,
            bounded: self.bounded,
            ..Default::default()
        };
        if self.rows == 0 {
            return s;
        }
        let st = self.steady();
        s.steady_stiffness_n_per_m = (st.error_m.abs() > 1e-9).then(|| st.f_hand_n / st.error_m);
        s.transparency_error = (st.f_contact_n.abs() > 0.01)
            .then(|| (st.f_hand_n - st.f_contact_n).abs() / st.f_contact_n.abs());
        s.steady = st;
        let n = self.rows as f64;
        s.tracking_error_mean_abs_m = self.sum_abs / n;
        s.tracking_error_rms_m = (self.sum_sq / n).sqrt();
        s.tracking_error_max_m = self.max_abs;
        s.peak_contact_n = self.peak_contact;
        s.first_contact_s = self.first_contact;
        s.operator_energy_j = self.energy;
        s.operator_energy_min_j = self.energy_min;
        s
    }
}

/// The summary of a run from its rows at every physics step `dt` \[s\] (t = 0 first) and what
/// `info` adds: [`SummaryAccumulator`] over `rows`.
pub fn summarize(rows: &[TraceRow], dt: f64, info: RunInfo) -> Summary {
    let mut acc = SummaryAccumulator::new(dt, rows.len() as u64);
    for r in rows {
        acc.push(r);
    }
    acc.finish(info)
}
