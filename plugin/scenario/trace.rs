//! The trace: one row per output period (the state at t = 0, then every `output_period`), SI, positions in the docs/model.md convention.
//!
//! `f_hand_n` is the force the hand exerts on the master rod and `f_contact_n` the force the
//! slave's end effector exerts on the environment, both positive along +x, so in steady contact
//! the two agree. Line flows are positive from master towards slave.

use std::io::Write;

/// Column names of `trace.csv`, in order.
pub const TRACE_COLUMNS: [&str; 19] = [
    "t_s",
    "x_hand_m",
    "x_master_m",
    "x_slave_m",
    "v_master_m_s",
    "v_slave_m_s",
    "f_hand_n",
    "f_contact_n",
    "p_m1_pa",
    "p_m2_pa",
    "p_s1_pa",
    "p_s2_pa",
    "mdot_l1_kg_s",
    "mdot_l2_kg_s",
    "spool_1",
    "spool_2",
    "u_1_v",
    "u_2_v",
    "faults_active",
];

/// One trace row.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize)]
pub struct TraceRow {
    /// Time \[s\].
    pub t_s: f64,
    /// Hand position \[m\] (the master position for a direct rod force).
    pub x_hand_m: f64,
    /// Master cylinder coordinate \[m\].
    pub x_master_m: f64,
    /// Slave cylinder coordinate \[m\].
    pub x_slave_m: f64,
    /// Master velocity [m/s].
    pub v_master_m_s: f64,
    /// Slave velocity [m/s].
    pub v_slave_m_s: f64,
    /// Force of the hand on the master rod, +x \[N\].
    pub f_hand_n: f64,
    /// Force of the end effector on the environment, +x \[N\].
    pub f_contact_n: f64,
    /// Master chamber 1 pressure [Pa abs].
    pub p_m1_pa: f64,
    /// Master chamber 2 pressure [Pa abs].
    pub p_m2_pa: f64,
    /// Slave chamber 1 pressure [Pa abs].
    pub p_s1_pa: f64,
    /// Slave chamber 2 pressure [Pa abs].
    pub p_s2_pa: f64,
    /// Line 1 mass flow, master → slave [kg/s].
    pub mdot_l1_kg_s: f64,
    /// Line 2 mass flow, master → slave [kg/s].
    pub mdot_l2_kg_s: f64,
    /// Valve 1 spool position [-].
    pub spool_1: f64,
    /// Valve 2 spool position [-].
    pub spool_2: f64,
    /// Valve 1 voltage \[V\].
    pub u_1_v: f64,
    /// Valve 2 voltage \[V\].
    pub u_2_v: f64,
    /// Number of faults active during the step [-].
    pub faults_active: f64,
}

impl TraceRow {
    /// Values in [`TRACE_COLUMNS`] order.
    pub fn values(&self) -> [f64; 19] {
        [
            self.t_s,
            self.x_hand_m,
            self.x_master_m,
            self.x_slave_m,
            self.v_master_m_s,
            self.v_slave_m_s,
            self.f_hand_n,
            self.f_contact_n,
            self.p_m1_pa,
            self.p_m2_pa,
            self.p_s1_pa,
            self.p_s2_pa,
            self.mdot_l1_kg_s,
            self.mdot_l2_kg_s,
            self.spool_1,
            self.spool_2,
            self.u_1_v,
            self.u_2_v,
            self.faults_active,
        ]
    }
    /// Whether every value is finite (unset optional columns are NaN and excluded by callers).
    pub fn all_finite(&self) -> bool {
        self.values()[..12].iter().all(|v| v.is_finite())
    }
}

/// Writes `x` as `{x:.9e}` (the traces' float format) into the reused buffer `buf` and returns
/// it as one field.
pub(crate) fn float_field(buf: &mut Vec<u8>, x: f64) -> &[u8] {
    buf.clear();
    // The same text as `core::fmt` (super::exp_format), in integers where it can be.
    if !super::exp_format::push_exp9(buf, x) {
        // Writing into a Vec cannot fail.
        let _ = write!(buf, "{x:.9e}");
    }
    buf
}

/// A trace written as CSV row by row as the run goes, with the [`TRACE_COLUMNS`] header (the
/// `csv` crate; each float formatted into one reused buffer: no per-value allocation).
pub struct TraceCsv<W: Write> {
    w: csv::Writer<W>,
    buf: Vec<u8>,
}

impl<W: Write> TraceCsv<W> {
    /// Writes the header.
    pub fn new(w: W) -> std::io::Result<Self> {
        let mut w = crate::output::csv_writer(w);
        w.write_record(TRACE_COLUMNS)?;
        Ok(Self { w, buf: Vec::new() })
    }

    /// Writes one row.
    pub fn row(&mut self, r: &TraceRow) -> std::io::Result<()> {
        for x in r.values() {
            self.w.write_field(float_field(&mut self.buf, x))?;
        }
        self.w.write_record(None::<&[u8]>)?;
        Ok(())
    }

    /// Flushes and returns the writer.
    pub fn finish(self) -> std::io::Result<W> {
        self.w.into_inner().map_err(|e| e.into_error())
    }
}

/// Writes rows as CSV with the [`TRACE_COLUMNS`] header ([`TraceCsv`]).
pub fn write_csv<W: Write>(w: W, rows: &[TraceRow]) -> std::io::Result<()> {
    let mut out = TraceCsv::new(w)?;
    for r in rows {
        out.row(r)?;
    }
    out.finish().map(drop)
}
