//! The cascaded stiffness controller (paper §4–5) closed around a linearised [`RigPlant`]:
//! the inner pressure loops, the outer position loop, and what the paper reads from them.
//!
//! # Equations (docs/model.md signs)
//! Inner loops, per line n: `u_n = K_p·(P_ref,n − P_mn)`, `P_ref,1 = P_eq − ΔP_ref/2`,
//! `P_ref,2 = P_eq + ΔP_ref/2`. Closing them around the plant gives
//! `H(s) = (x_m − x_s)/ΔP_ref` [m/Pa]. Outer loop: `ΔP_ref = K_s·(x_m − x_s)/A_p`, so with the
//! negative-feedback convention the loop gain is `L(s) = −(K_s/A_p)·H(s)` and the closed loop
//! is `A_cl = A_i + B_r·(K_s/A_p)·C_e` (`C_e` the output row of `x_m − x_s`).
//!
//! Sampled controller (the experiment's 1 kHz): the plant is discretised by zero-order hold at
//! the control period `T` and the same algebra is done on `Φ`, `Γ`. This matches the simulation,
//! where the controller reads its sensors at `t_k` and holds its voltages over `[t_k, t_k + T)`,
//! for everything the loop itself decides: margins, poles, responses to held inputs. A
//! prescribed master, though, moves continuously between samples; the ZOH model would hold its
//! motion too. Responses to the master's motion of the sampled loop (tracking, transmitted
//! impedance) are the sampled-data response at the fundamental instead
//! ([`StiffnessLoop::sampled_motion_response`], derivation in [`hybrid`]).
//!
//! Derived figures:
//! - transmission stiffness `F/x_m` [N/m] with the slave held and a force on the free master
//!   (paper Fig. 11): `1/G_{x_m,F}(0)`; with `K_p = 0` this is the passive (open-loop) gas
//!   coupling;
//! - tracking bandwidth \[Hz\]: the lowest frequency at which `|x_s/x_m|` falls 3 dB below its
//!   low-frequency value, with the master motion prescribed.
//!
//! # Source
//! Paper §4 (Fig. 5–7), eq. 16–17; margins and ZOH: [`super::lti`].
//!
//! # Limitations
//! Linear about the operating point: spool and voltage saturation, flow nonlinearity at large
//! openings and end stops are absent. The sampled model has no computation delay (as the
//! simulation).

pub mod hybrid;

pub use hybrid::MotionResponse;

use super::lti::{
    log_grid, margins_from_samples, unstable_count, Domain, FreqEvaluator, Lti, Margins,
};

/// Relative margin of the stability tests ([`Lti::is_stable`]): a pole within `1e-9` of the
/// boundary (relative to the largest pole's magnitude) counts as not stable, so round-off on a
/// marginal mode (a conserved gas mass) is never reported as stable.
pub const STABILITY_TOL: f64 = 1e-9;
use super::plant::{Load, RigPlant};
use super::reduce::{reduce_ports, Ports, Reduction, REDUCE_MIN_ORDER, REDUCTION_TOL};
use nalgebra::{Complex, DMatrix};

/// Continuous controller, or sampled at its period with zero-order hold.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Timing {
    /// Continuous-time controller.
    Continuous,
    /// Sampled at the controller's period (ZOH).
    Sampled,
}

/// A controller loop around a plant.
#[derive(Clone, Debug)]
pub struct StiffnessLoop {
    /// The linearised plant.
    pub plant: RigPlant,
    /// Controller index in the network.
    pub controller: usize,
    /// Area for force → pressure `A_p` \[m²\].
    pub area: f64,
    /// Control period \[s\].
    pub period: f64,
    /// Master cylinder index.
    pub master: usize,
    /// Slave cylinder index.
    pub slave: usize,
    valves: [usize; 2],
    p_out: [usize; 2],
    /// The plant's ZOH equivalent at `period`, computed when first asked for (a matrix
    /// exponential of the (reduced) plant, and only sampled analyses need it).
    sampled: std::sync::OnceLock<Lti>,
    /// The plant reduced by [`super::reduce`] when its order is at least
    /// [`REDUCE_MIN_ORDER`], computed when first asked for (`None`: not reduced).
    reduced: std::sync::OnceLock<Option<Reduction>>,
    /// Plants of this order and above are reduced ([`Self::reduce_from`]).
    reduce_from: usize,
}

/// What one `(K_p, K_s)` point gives.
#[derive(Clone, Debug, PartialEq)]
pub struct LoopAnalysis {
    /// Inner gain [V/Pa].
    pub kp: f64,
    /// Outer gain [N/m].
    pub ks: f64,
    /// Margins of `L`.
    pub margins: Margins,
    /// Whether the closed loop (inner and outer) is stable. (The inner loops alone:
    /// [`StiffnessLoop::inner_is_stable`], an eigenvalue decomposition of its own.)
    pub closed_loop_stable: bool,
    /// Closed-loop poles (`s` [1/s] continuous, `z` sampled).
    pub poles: Vec<Complex<f64>>,
}

impl LoopAnalysis {
    /// The analysis of one point from its margins and closed-loop poles (in `domain`).
    fn of(kp: f64, ks: f64, margins: Margins, poles: Vec<Complex<f64>>, domain: Domain) -> Self {
        Self {
            kp,
            ks,
            margins,
            closed_loop_stable: unstable_count(&poles, domain, STABILITY_TOL) == 0,
            poles,
        }
    }
}

/// Where the loops' signals sit among a plant model's inputs and outputs: the two valves'
/// voltages, the master's force and (prescribed master) motion `X`, `V` at `motion`,
/// `motion + 1`; the two pressure sensors and both positions.
#[derive(Clone, Copy, Debug)]
struct LoopIo {
    valves: [usize; 2],
    force: usize,
    motion: Option<usize>,
    p: [usize; 2],
    xm: usize,
    xs: usize,
}

impl LoopIo {
    /// These inputs and outputs, in the order [`Self::selected`] indexes them.
    fn ports(&self) -> Ports {
        let mut inputs = vec![self.valves[0], self.valves[1], self.force];
        if let Some(m) = self.motion {
            inputs.extend([m, m + 1]);
        }
        Ports {
            inputs,
            outputs: vec![self.p[0], self.p[1], self.xm, self.xs],
        }
    }

    /// The same signals in the model that has only [`Self::ports`] (a reduction's).
    fn selected(&self) -> Self {
        Self {
            valves: [0, 1],
            force: 2,
            motion: self.motion.map(|_| 3),
            p: [0, 1],
            xm: 2,
            xs: 3,
        }
    }
}

impl StiffnessLoop {
    /// The loop of controller `controller` of the plant's network.
    pub fn new(plant: RigPlant, controller: usize) -> Option<Self> {
        let net = &plant.network;
        let c = net.controllers().get(controller)?.clone();
        let master = net.sensor_cylinder(c.xm)?;
        let slave = net.sensor_cylinder(c.xs)?;
        Some(Self {
            controller,
            area: c.area,
            period: c.period,
            master,
            slave,
            valves: c.valves,
            p_out: [plant.output_sensor(c.p[0]), plant.output_sensor(c.p[1])],
            sampled: std::sync::OnceLock::new(),
            reduced: std::sync::OnceLock::new(),
            reduce_from: REDUCE_MIN_ORDER,
            plant,
        })
    }

    /// The continuous plant the loop analyses use: the plant itself, or for models of order
    /// [`REDUCE_MIN_ORDER`] and above its reduction ([`super::reduce`], checked to
    /// [`REDUCTION_TOL`] up to `100/T`, which the ZOH folds into the band) when it succeeds.
    fn model(&self) -> &Lti {
        match self.reduction() {
            Some(r) => &r.lti,
            None => &self.plant.lti,
        }
    }

    /// The same loop with plants of order `order` and above reduced (default
    /// [`REDUCE_MIN_ORDER`]; `usize::MAX`: never), kept by [`Self::with_loads`].
    #[must_use]
    pub fn reduce_from(mut self, order: usize) -> Self {
        self.reduce_from = order;
        self.reduced = std::sync::OnceLock::new();
        self.sampled = std::sync::OnceLock::new();
        self
    }

    /// The reduction of the plant the analyses run on (`None`: the full plant is used — below
    /// the reduction threshold ([`Self::reduce_from`]), or the reduction did not reach its
    /// tolerance).
    pub fn reduction(&self) -> Option<&Reduction> {
        if self.plant.lti.order() < self.reduce_from {
            return None;
        }
        self.reduced
            .get_or_init(|| {
                let f_hi = (100.0 / self.period).max(1e4);
                {
                    // The pistons' states join the lines' ends: the band solve's border.
                    let p = &self.plant;
                    reduce_ports(
                        &p.lti,
                        self.plant_io().ports(),
                        &p.piston_states(),
                        f_hi,
                        REDUCTION_TOL,
                    )
                }
            })
            .as_ref()
    }

    /// Where the loops' signals sit among the full plant's inputs and outputs.
    fn plant_io(&self) -> LoopIo {
        let p = &self.plant;
        LoopIo {
            valves: [p.input_valve(self.valves[0]), p.input_valve(self.valves[1])],
            force: p.input_force(self.master),
            motion: p.input_motion(self.master),
            p: self.p_out,
            xm: p.output_position(self.master),
            xs: p.output_position(self.slave),
        }
    }

    fn base(&self, timing: Timing) -> &Lti {
        match timing {
            Timing::Continuous => self.model(),
            Timing::Sampled => self.sampled.get_or_init(|| self.model().zoh(self.period)),
        }
    }

    /// The plant with the inner pressure loops closed at gain `kp` [V/Pa]. Inputs
    /// `[ΔP_ref \[Pa\], F_master \[N\], X_master \[m\], V_master [m/s]]` (the last two are zero
    /// columns unless the master is prescribed); outputs
    /// `[x_m − x_s, x_m, x_s \[m\], P_m1, P_m2 \[Pa\]]`. Sampled, every input is held over the
    /// period: the motion columns then describe a master moving in steps, not a continuously
    /// moving one (for that: [`Self::sampled_motion_response`]).
    pub fn inner(&self, kp: f64, timing: Timing) -> Lti {
        self.inner_of(self.base(timing), &self.model_io(), kp)
    }

    /// Where the loops' signals sit among [`Self::model`]'s inputs and outputs.
    fn model_io(&self) -> LoopIo {
        match self.reduction() {
            Some(_) => self.plant_io().selected(),
            None => self.plant_io(),
        }
    }

    /// Inner and outer loops closed at `kp` [V/Pa], `ks` [N/m] around the full continuous
    /// plant (never reduced): for evaluations at a few frequencies, which the band solve makes
    /// cheap and exact.
    pub fn closed_full(&self, kp: f64, ks: f64) -> Lti {
        self.close_outer(&self.inner_of(&self.plant.lti, &self.plant_io(), kp), ks)
    }

    /// [`Self::inner`] around the plant model `g` (the plant, its reduction or their ZOH),
    /// with the loops' signals at `io` among `g`'s inputs and outputs.
    fn inner_of(&self, g: &Lti, io: &LoopIo, kp: f64) -> Lti {
        let n = g.order();
        // u = K_p·(s·ΔP_ref − C_p·z − D_p·w), s = [−1/2, +1/2].
        let mut a = g.a.clone();
        let mut b = DMatrix::zeros(n, 4);
        let signs = [-0.5, 0.5];
        let motion = io.motion;
        // The plant's own input columns first; the controller's reaction to the prescribed
        // motion (through the pressure sensors' feed-through) is added to them below.
        b.column_mut(1).copy_from(&g.b.column(io.force));
        if let Some(m) = motion {
            b.column_mut(2).copy_from(&g.b.column(m));
            b.column_mut(3).copy_from(&g.b.column(m + 1));
        }
        for (k, &sign) in signs.iter().enumerate() {
            let bu = g.b.column(io.valves[k]);
            let cp = g.c.row(io.p[k]);
            a -= kp * bu * cp;
            for i in 0..n {
                b[(i, 0)] += kp * sign * bu[i];
            }
            if let Some(m) = motion {
                for j in 0..2 {
                    let dp = g.d[(io.p[k], m + j)];
                    for i in 0..n {
                        b[(i, 2 + j)] -= kp * bu[i] * dp;
                    }
                }
            }
        }
        let (om, os) = (io.xm, io.xs);
        let rows = [om, os, io.p[0], io.p[1]];
        let mut c = DMatrix::zeros(5, n);
        let mut d = DMatrix::zeros(5, 4);
        for (r, &src) in rows.iter().enumerate() {
            c.row_mut(r + 1).copy_from(&g.c.row(src));
        }
        let e = g.c.row(om) - g.c.row(os);
        c.row_mut(0).copy_from(&e);
        if let Some(m) = motion {
            // Direct feed-through of the prescribed coordinate and the pressure sensors.
            for j in 0..2 {
                for (r, &src) in rows.iter().enumerate() {
                    d[(r + 1, 2 + j)] = g.d[(src, m + j)];
                }
                d[(0, 2 + j)] = g.d[(om, m + j)] - g.d[(os, m + j)];
            }
            // The pressures also see the controller's own output through D = 0 only.
        }
        Lti {
            a,
            b,
            c,
            d,
            domain: g.domain,
        }
    }

    /// Inner and outer loops closed at `kp` [V/Pa], `ks` [N/m]; inputs and outputs as
    /// [`Self::inner`] with `ΔP_ref` now internal (its column stays as an additive reference).
    pub fn closed(&self, kp: f64, ks: f64, timing: Timing) -> Lti {
        self.close_outer(&self.inner(kp, timing), ks)
    }

    /// Closes the outer loop `ΔP_ref = (K_s/A_p)·(x_m − x_s)` around `inner` (from
    /// [`Self::inner`]) at `ks` [N/m].
    pub fn close_outer(&self, inner: &Lti, ks: f64) -> Lti {
        let mut l = inner.clone();
        let k = ks / self.area;
        let br = l.b.column(0).into_owned();
        let ce = l.c.row(0).into_owned();
        l.a += k * &br * &ce;
        // Feed-through of a prescribed master into ΔP_ref.
        for j in 2..4 {
            let dj = l.d[(0, j)];
            let bj = &br * (k * dj);
            let mut col = l.b.column_mut(j);
            col += bj;
        }
        l
    }

    /// The same rig, network and operating point with the master and slave held by other
    /// loads (re-linearised: the state set changes with [`Load::Fixed`]).
    pub fn with_loads(&self, master: Load, slave: Load) -> Option<Self> {
        let p = &self.plant;
        let mut loads = p.loads.clone();
        loads[self.master] = master;
        loads[self.slave] = slave;
        let p_eq = p.network.controllers()[self.controller].p_eq;
        let plant = RigPlant::new(&p.network, &p.masses, &loads, &p.x0, p_eq);
        Self::new(plant, self.controller).map(|l| l.reduce_from(self.reduce_from))
    }

    /// `H(f) = (x_m − x_s)/ΔP_ref` [m/Pa] at `freq_hz` with the inner loops closed.
    pub fn h(&self, inner: &Lti, freq_hz: f64) -> Complex<f64> {
        inner.freq_response(freq_hz, 0, 0)
    }

    /// Whether the inner (pressure) loops alone are stable at `kp` [V/Pa]: the Nyquist
    /// criterion's open-loop pole count for `L`. One eigenvalue decomposition (kept out of
    /// [`Self::analyse`], which nothing needs it for).
    pub fn inner_is_stable(&self, kp: f64, timing: Timing) -> bool {
        self.inner(kp, timing).is_stable(STABILITY_TOL)
    }

    /// Default frequency grid \[Hz\]: 1 mHz to 1 kHz (or Nyquist), 80 points per decade.
    pub fn default_grid(&self, timing: Timing) -> Vec<f64> {
        let hi = match timing {
            Timing::Continuous => 1e3,
            Timing::Sampled => 0.999 * 0.5 / self.period,
        };
        log_grid(1e-3, hi, 80)
    }

    /// Margins, stability and poles at `(kp, ks)`.
    pub fn analyse(&self, kp: f64, ks: f64, timing: Timing, freqs: &[f64]) -> LoopAnalysis {
        let inner = self.inner(kp, timing);
        // The closed loop's poles and the inner loop's frequency response are independent
        // O(n³) steps (one eigenvalue decomposition, one Hessenberg reduction or band ordering).
        let (poles, margins) = super::join(
            || self.close_outer(&inner, ks).poles(),
            || {
                let ev = inner.evaluator();
                let h = ev.freq_responses(freqs, 0, 0);
                self.margins_with(&ev, &h, ks, freqs)
            },
        );
        LoopAnalysis::of(kp, ks, margins, poles, inner.domain)
    }

    /// [`Self::analyse`] with the inner loop and `H` on `freqs` precomputed (for maps: `H`
    /// does not depend on `K_s`).
    pub fn analyse_with(
        &self,
        inner: &Lti,
        h: &[Complex<f64>],
        kp: f64,
        ks: f64,
        freqs: &[f64],
    ) -> LoopAnalysis {
        self.analyse_evaluated(inner, &inner.evaluator(), h, kp, ks, freqs)
    }

    /// [`Self::analyse_with`] with the inner loop's evaluator already built (it is the O(n³)
    /// part for models with distributed lines).
    fn analyse_evaluated(
        &self,
        inner: &Lti,
        ev: &FreqEvaluator,
        h: &[Complex<f64>],
        kp: f64,
        ks: f64,
        freqs: &[f64],
    ) -> LoopAnalysis {
        let margins = self.margins_with(ev, h, ks, freqs);
        // One eigenvalue decomposition per model: the poles and their stability.
        let poles = self.close_outer(inner, ks).poles();
        LoopAnalysis::of(kp, ks, margins, poles, inner.domain)
    }

    /// Margins of `L = −(K_s/A_p)·H` at `ks` [N/m] from `H` sampled on `freqs` (`h`) and the
    /// inner loop's evaluator `ev` (for the refinement between grid points).
    pub fn margins_with(
        &self,
        ev: &FreqEvaluator,
        h: &[Complex<f64>],
        ks: f64,
        freqs: &[f64],
    ) -> Margins {
        self.margins_of(&|f| ev.freq_response(f, 0, 0), h, ks, freqs)
    }

    /// [`Self::margins_with`] with `H(f)` from `h_at` (a map row memoises it: the phase
    /// refinements are the same frequencies for every `K_s` of the row).
    pub fn margins_of(
        &self,
        h_at: &dyn Fn(f64) -> Complex<f64>,
        h: &[Complex<f64>],
        ks: f64,
        freqs: &[f64],
    ) -> Margins {
        let k = -ks / self.area;
        let vals: Vec<Complex<f64>> = h.iter().map(|z| z * k).collect();
        let lf = |f: f64| h_at(f) * k;
        margins_from_samples(&lf, freqs, &vals)
    }

    /// The loop gain `L = −(K_s/A_p)·H` as a model: input `ΔP_ref` \[Pa\] (column 0), output 0
    /// (`−(K_s/A_p)·(x_m − x_s)` \[Pa\]); dimensionless as a loop gain.
    pub fn loop_gain_lti(&self, kp: f64, ks: f64, timing: Timing) -> Lti {
        let mut l = self.inner(kp, timing);
        let k = -ks / self.area;
        l.c *= k;
        l.d *= k;
        l
    }

    /// Loop gain `L(f) = −(K_s/A_p)·H(f)` at `freq_hz`.
    pub fn loop_gain(&self, kp: f64, ks: f64, timing: Timing, freq_hz: f64) -> Complex<f64> {
        self.loop_gain_lti(kp, ks, timing)
            .freq_response(freq_hz, 0, 0)
    }
}

/// Static transmission stiffness `F/x_m` [N/m]: slave held, force on the free master
/// (paper Fig. 11), from the linear model of `loop_`'s network at its operating point.
/// `kp = 0` gives the passive coupling (spools centred, trapped gas).
pub fn held_stiffness(template: &StiffnessLoop, kp: f64, ks: f64) -> f64 {
    let Some(l) = template.with_loads(Load::Free, Load::Fixed) else {
        return f64::NAN;
    };
    let cl = l.closed_full(kp, ks);
    // Evaluate at 1 µHz rather than s = 0: with the spools centred the trapped gas mass of each
    // side is a conserved quantity (an eigenvalue at 0 that the force does not excite), which
    // makes sI − A singular at exactly s = 0. At 1 µHz the quasi-static gain differs from the
    // static one by O((ω/ω_1)²) < 1e-12.
    1.0 / cl.evaluator().freq_response(1e-6, 1, 1).re
}

/// Tracking response `x_s/x_m` [-] at `f` \[Hz\] with the master's motion prescribed and the
/// slave free (NaN if the loop cannot be built): the complex gain from a sinusoidal master
/// motion to the slave's, so a master amplitude `X` leaves a tracking error `|1 − G|·X`.
pub fn tracking_response(
    template: &StiffnessLoop,
    kp: f64,
    ks: f64,
    timing: Timing,
    f: f64,
) -> Complex<f64> {
    let Some(l) = template.with_loads(Load::Fixed, Load::Free) else {
        return Complex::new(f64::NAN, f64::NAN);
    };
    match timing {
        // One frequency: the full continuous model's band solve is exact and cheap.
        Timing::Continuous => {
            let cl = l.closed_full(kp, ks);
            tracking_gain(&cl, &cl.evaluator(), f)
        }
        // The master moves continuously between the controller's samples: the sampled-data
        // response (of the reduced plant when there is one).
        Timing::Sampled => l.sampled_motion_response(kp, ks, &[f])[0][2],
    }
}

/// `x_s/x_m` at `f` \[Hz\] of a continuous closed loop built with the master fixed
/// (prescribed), `ev` its [`Lti::evaluator`] (O(n²) per frequency).
fn tracking_gain(cl: &Lti, ev: &FreqEvaluator, f: f64) -> Complex<f64> {
    let v = cl.freq_var(f);
    let w = 2.0 * std::f64::consts::PI * f;
    // Prescribed motion X with V = s·X.
    let g = ev.eval_inputs_at(v, 2, &[2, 3]);
    g[0] + g[1] * Complex::new(0.0, w)
}

/// Tracking bandwidth \[Hz\]: the master prescribed, the lowest frequency where
/// `|x_s/x_m|` is 3 dB below its value at the lowest grid frequency (NaN if not reached).
pub fn tracking_bandwidth(template: &StiffnessLoop, kp: f64, ks: f64, timing: Timing) -> f64 {
    let Some(l) = template.with_loads(Load::Fixed, Load::Free) else {
        return f64::NAN;
    };
    let grid = l.default_grid(timing);
    // The whole grid at once, in parallel (the crossing is usually in its upper part, so an
    // early exit saves less than the second core gives).
    let mags: Vec<f64> = match timing {
        Timing::Continuous => {
            let cl = l.closed(kp, ks, timing);
            let ev = cl.evaluator();
            let gain = |&f: &f64| tracking_gain(&cl, &ev, f).norm();
            #[cfg(feature = "parallel")]
            {
                use rayon::prelude::*;
                grid.par_iter().map(gain).collect()
            }
            #[cfg(not(feature = "parallel"))]
            {
                grid.iter().map(gain).collect()
            }
        }
        Timing::Sampled => l
            .sampled_motion_response(kp, ks, &grid)
            .iter()
            .map(|g| g[2].norm())
            .collect(),
    };
    let target = mags[0] / 2f64.sqrt();
    for k in 1..grid.len() {
        if mags[k] < target {
            // Log-linear interpolation between the two grid points.
            let (f0, m0, f, m) = (grid[k - 1], mags[k - 1], grid[k], mags[k]);
            let t = (target.ln() - m0.ln()) / (m.ln() - m0.ln());
            return (f0.ln() + t * (f.ln() - f0.ln())).exp();
        }
    }
    f64::NAN
}
