//! The fit: parameter patterns resolved against the scenario, the least-squares problem in
//! `ln θ` and the Levenberg–Marquardt iteration.
//!
//! # Why not the crate
//! `levenberg-marquardt` 0.15.0 (MINPACK's `lmder` on nalgebra) was tried in a scratch crate
//! on 2026-12-18 and not adopted. Measured: it resolves to the nalgebra 0.34.2 this crate
//! already builds, so it adds one compilation unit: 0.4 s for `levenberg-marquardt` itself
//! plus 0.3 s for its build script (`cargo build --release -j1 --timings`, clean target,
//! load average about 3 on 2 cores from other work; the whole scratch crate with nalgebra took
//! 39.6 s). A two-parameter decay fit converged (`ResidualsZero`). So build time is no
//! reason against it. Not
//! measured: iteration counts or run time on our calibration problems, since the
//! residuals here are whole simulations. The reasons are in the interface, not in speed:
//! `LeastSquaresProblem::residuals`/`jacobian` take `&self` and return `Option`, while ours
//! run simulations through `&mut self` (it counts evaluations) and fail with a typed
//! [`CalibrationError`] naming the scenario and the parameter values, which an `Option` would
//! drop; the crate is unconstrained, while this iteration keeps `ln θ` inside each parameter's
//! bound, caps a step at `MAX_LOG_STEP` decades and reports its own [`StopReason`] (exact fit,
//! step or cost tolerance) in the calibration report. `calibrate_with` (setup, loop and
//! report) is about 190 lines.

use super::{
    apply, eval_metrics, Bound, CalibrationError, CalibrationReport, DMatrix, DVector, FitParam,
    Matches, Metric, Scenario, Sensitivities, StopReason, Target, TargetResult, Timing, COST_FLOOR,
    COST_TOLERANCE, FD_STEP, MAX_ITERATIONS, MAX_LOG_STEP, STEP_TOLERANCE,
};

/// A resolved fit parameter: pattern, matches, start, unit, bound, `ln θ` limits.
pub(super) struct Resolved {
    name: String,
    matches: Vec<String>,
    initial: f64,
    unit: &'static str,
    bound: Bound,
    lo: f64,
    hi: f64,
}

pub(super) fn resolve(
    base: &Scenario,
    params: &[String],
) -> Result<Vec<Resolved>, CalibrationError> {
    let file = &base.file;
    let bad = |name: &str, message: String| CalibrationError::BadParameter {
        file: file.clone(),
        name: name.to_string(),
        message,
    };
    let mut out: Vec<Resolved> = Vec::new();
    let mut scratch = base.clone();
    for name in params {
        let mut m = Matches {
            pattern: name,
            hits: Vec::new(),
        };
        scratch.visit_params(&mut m);
        let Some((_, v0, unit, bound)) = m.hits.first().cloned() else {
            return Err(CalibrationError::UnknownParameter {
                file: file.clone(),
                name: name.clone(),
            });
        };
        let mut lo = f64::NEG_INFINITY;
        let mut hi = f64::INFINITY;
        for (n, v, u, b) in &m.hits {
            if (v - v0).abs() > 1e-12 * v0.abs() {
                return Err(bad(
                    name,
                    format!(
                        "its matches start from different values ({} = {v0}, {n} = {v}); fit \
                         them separately or set them equal first",
                        m.hits[0].0
                    ),
                ));
            }
            if *u != unit {
                return Err(bad(
                    name,
                    format!("its matches have different units ({unit}, {u})"),
                ));
            }
            let interval = match *b {
                Bound::Open(a, c) => Some((a, c)),
                // Closed bounds are clamped to the same relative 1e-9 inside their ends.
                Bound::Closed(a, c) => Some((a, c)),
                Bound::PositiveAtMost(c) => Some((0.0, c)),
                Bound::Positive | Bound::NonNegative => None,
            };
            if let Some((a, c)) = interval {
                if c <= 0.0 {
                    return Err(bad(
                        name,
                        format!("bound {} admits no positive value", b.describe()),
                    ));
                }
                if a > 0.0 {
                    lo = lo.max(a.ln() + 1e-9);
                }
                if c.is_finite() {
                    hi = hi.min(c.ln() - 1e-9);
                }
            }
        }
        if !(v0.is_finite() && v0 > 0.0) {
            return Err(bad(
                name,
                format!(
                    "initial value {v0} {unit}: fitting is in ln θ, so it must start finite \
                     and > 0"
                ),
            ));
        }
        if let Some(prev) = out
            .iter()
            .find(|r| r.matches.iter().any(|x| m.hits.iter().any(|h| &h.0 == x)))
        {
            return Err(bad(
                name,
                format!("sets the same parameters as `{}`", prev.name),
            ));
        }
        out.push(Resolved {
            name: name.clone(),
            matches: m.hits.into_iter().map(|h| h.0).collect(),
            initial: v0,
            unit,
            bound,
            lo,
            hi,
        });
    }
    Ok(out)
}

/// The least-squares problem in `u = ln θ`.
pub(super) struct Problem<'a> {
    base: &'a Scenario,
    params: &'a [Resolved],
    metrics: Vec<Metric>,
    targets: Vec<f64>,
    sigmas: Vec<f64>,
    timing: Timing,
    evaluations: usize,
}

impl Problem<'_> {
    fn describe(&self, u: &[f64]) -> String {
        self.params
            .iter()
            .zip(u)
            .map(|(p, x)| format!("{} = {:e} {}", p.name, x.exp(), p.unit))
            .collect::<Vec<_>>()
            .join(", ")
    }

    fn metrics_at(&mut self, u: &[f64]) -> Result<Vec<f64>, CalibrationError> {
        self.evaluations += 1;
        let values: Vec<(String, f64)> = self
            .params
            .iter()
            .zip(u)
            .map(|(p, x)| (p.name.clone(), x.exp()))
            .collect();
        let sc = apply(self.base, &values)?;
        eval_metrics(&sc, &self.metrics, self.timing).map_err(|e| match e {
            CalibrationError::MetricUndefined {
                file,
                metric,
                value,
                ..
            } => CalibrationError::MetricUndefined {
                file,
                metric,
                value,
                at: self.describe(u),
            },
            other => other,
        })
    }

    fn residuals(&self, m: &[f64]) -> DVector<f64> {
        DVector::from_iterator(
            m.len(),
            m.iter()
                .zip(&self.targets)
                .zip(&self.sigmas)
                .map(|((m, t), s)| (m - t) / s),
        )
    }

    /// `∂m_i/∂u_j` by central differences (one-sided next to a bound).
    fn jacobian(&mut self, u: &[f64], m0: &[f64]) -> Result<DMatrix<f64>, CalibrationError> {
        let n = u.len();
        let mut jac = DMatrix::zeros(m0.len(), n);
        for j in 0..n {
            let (lo, hi) = (self.params[j].lo, self.params[j].hi);
            let mut at = |d: f64| -> Option<Result<Vec<f64>, CalibrationError>> {
                let x = u[j] + d;
                if x < lo || x > hi {
                    return None;
                }
                let mut v = u.to_vec();
                v[j] = x;
                Some(self.metrics_at(&v))
            };
            let plus = at(FD_STEP);
            let minus = at(-FD_STEP);
            let col: Vec<f64> = match (plus, minus) {
                (Some(Ok(p)), Some(Ok(q))) => p
                    .iter()
                    .zip(&q)
                    .map(|(a, b)| (a - b) / (2.0 * FD_STEP))
                    .collect(),
                (Some(Ok(p)), _) => p.iter().zip(m0).map(|(a, b)| (a - b) / FD_STEP).collect(),
                (_, Some(Ok(q))) => q.iter().zip(m0).map(|(a, b)| (b - a) / FD_STEP).collect(),
                (p, q) => {
                    let message = match p.or(q) {
                        Some(Err(e)) => e.to_string(),
                        _ => "both sides lie outside the parameter's bound".into(),
                    };
                    return Err(CalibrationError::FiniteDifference {
                        file: self.base.file.clone(),
                        name: self.params[j].name.clone(),
                        value: u[j].exp(),
                        message,
                    });
                }
            };
            for (i, c) in col.into_iter().enumerate() {
                jac[(i, j)] = c;
            }
        }
        Ok(jac)
    }

    fn weighted(&self, jac: &DMatrix<f64>) -> DMatrix<f64> {
        let mut w = jac.clone();
        for (i, s) in self.sigmas.iter().enumerate() {
            w.row_mut(i).scale_mut(1.0 / s);
        }
        w
    }
}

/// Fits the parameters `params` (dotted patterns, SI) of `base` so that the metrics of
/// `targets` (evaluated with `timing`) meet their values, by Levenberg–Marquardt in `ln θ`
/// (see the module docs). Works with fewer targets than parameters (flagged
/// [`CalibrationReport::underdetermined`]). Errors name the file and the parameter or target;
/// nothing panics on bad input.
pub fn calibrate(
    base: &Scenario,
    params: &[String],
    targets: &[Target],
    timing: Timing,
) -> Result<CalibrationReport, CalibrationError> {
    calibrate_with(base, params, targets, timing, &mut |_, _| {})
}

/// [`calibrate`] reporting its progress: `progress(iteration, cost)` before each trial step
/// (`cost = ½·Σ r²` of the current point; at most [`super::MAX_ITERATIONS`] calls). Each step
/// costs a linearisation per parameter: on distributed lines, seconds.
#[expect(
    clippy::too_many_lines,
    reason = "the Levenberg-Marquardt iteration as one loop: Jacobian, damped step, acceptance, stopping rules, in the order of the algorithm"
)]
pub fn calibrate_with(
    base: &Scenario,
    params: &[String],
    targets: &[Target],
    timing: Timing,
    progress: &mut dyn FnMut(usize, f64),
) -> Result<CalibrationReport, CalibrationError> {
    let file = base.file.clone();
    if params.is_empty() {
        return Err(CalibrationError::Empty {
            file,
            message: "no parameter to fit".into(),
        });
    }
    if targets.is_empty() {
        return Err(CalibrationError::Empty {
            file,
            message: "no target to fit to".into(),
        });
    }
    let sigmas = targets
        .iter()
        .map(Target::sigma_checked)
        .collect::<Result<Vec<_>, _>>()?;
    let resolved = resolve(base, params)?;
    let mut pb = Problem {
        base,
        params: &resolved,
        metrics: targets.iter().map(|t| t.metric).collect(),
        targets: targets.iter().map(|t| t.value).collect(),
        sigmas,
        timing,
        evaluations: 0,
    };
    let n = resolved.len();
    let mut u: Vec<f64> = resolved
        .iter()
        .map(|p| p.initial.ln().clamp(p.lo, p.hi))
        .collect();
    let m_initial = pb.metrics_at(&u)?;
    let mut m = m_initial.clone();
    let mut r = pb.residuals(&m);
    let initial_cost = 0.5 * r.norm_squared();
    let mut cost = initial_cost;
    let mut jac = pb.jacobian(&u, &m)?;
    let mut jac_fresh = true;
    let mut lambda: Option<f64> = None;
    let mut nu = 2.0;
    let mut iterations = 0;
    let mut stop = StopReason::MaxIterations;
    while iterations < MAX_ITERATIONS {
        if cost < COST_FLOOR {
            stop = StopReason::ExactFit;
            break;
        }
        if !jac_fresh {
            jac = pb.jacobian(&u, &m)?;
            jac_fresh = true;
        }
        iterations += 1;
        let jw = pb.weighted(&jac);
        let a = jw.transpose() * &jw;
        let g = jw.transpose() * &r;
        let max_diag = (0..n).map(|j| a[(j, j)]).fold(0.0, f64::max);
        let floor = if max_diag > 0.0 {
            1e-12 * max_diag
        } else {
            1e-30
        };
        let lam = *lambda.get_or_insert(1e-3 * max_diag.max(floor));
        let mut sys = a.clone();
        for j in 0..n {
            sys[(j, j)] += lam * a[(j, j)].max(floor);
        }
        let Some(chol) = sys.cholesky() else {
            lambda = Some(lam * nu);
            nu *= 2.0;
            continue;
        };
        let mut delta = chol.solve(&(-&g));
        let big = delta.amax();
        if big > MAX_LOG_STEP {
            delta *= MAX_LOG_STEP / big;
        }
        let u_new: Vec<f64> = (0..n)
            .map(|j| (u[j] + delta[j]).clamp(resolved[j].lo, resolved[j].hi))
            .collect();
        let step = DVector::from_iterator(n, (0..n).map(|j| u_new[j] - u[j]));
        if step.amax() < STEP_TOLERANCE {
            stop = StopReason::StepTolerance;
            break;
        }
        let predicted = -(g.dot(&step) + 0.5 * step.dot(&(&a * &step)));
        progress(iterations, cost);
        let trial = pb.metrics_at(&u_new).ok().map(|mn| {
            let rn = pb.residuals(&mn);
            let cn = 0.5 * rn.norm_squared();
            (mn, rn, cn)
        });
        match trial {
            Some((mn, rn, cn)) if cn < cost => {
                let decrease = cost - cn;
                if predicted > 0.0 {
                    let rho = decrease / predicted;
                    let f = (1.0f64 / 3.0).max(1.0 - (2.0 * rho - 1.0).powi(3));
                    lambda = Some(lam * f);
                }
                nu = 2.0;
                u = u_new;
                m = mn;
                r = rn;
                let old = cost;
                cost = cn;
                jac_fresh = false;
                if decrease <= COST_TOLERANCE * old {
                    stop = StopReason::CostTolerance;
                    break;
                }
            }
            _ => {
                lambda = Some(lam * nu);
                nu *= 2.0;
            }
        }
    }
    if !jac_fresh {
        jac = pb.jacobian(&u, &m)?;
    }
    let jw = pb.weighted(&jac);
    let underdetermined = targets.len() < n;
    let condition_number = if underdetermined {
        f64::INFINITY
    } else {
        let sv = jw.clone().svd(false, false).singular_values;
        let (smax, smin) = (sv.max(), sv.min());
        if smin > 0.0 {
            (smax / smin).powi(2)
        } else {
            f64::INFINITY
        }
    };
    let sensitivities = Sensitivities {
        metrics: targets.iter().map(|t| t.metric.name()).collect(),
        params: resolved.iter().map(|p| p.name.clone()).collect(),
        elasticity: (0..targets.len())
            .map(|i| (0..n).map(|j| jac[(i, j)] / m[i]).collect())
            .collect(),
    };
    let params_out = resolved
        .iter()
        .zip(&u)
        .map(|(p, x)| FitParam {
            name: p.name.clone(),
            matches: p.matches.clone(),
            initial: p.initial,
            value: x.exp(),
            unit: p.unit,
            bound: p.bound,
            at_bound: *x <= p.lo || *x >= p.hi,
        })
        .collect();
    let targets_out = targets
        .iter()
        .enumerate()
        .map(|(i, t)| TargetResult {
            metric: t.metric,
            unit: t.metric.unit(),
            target: t.value,
            sigma: pb.sigmas[i],
            before: m_initial[i],
            after: m[i],
            residual: r[i],
        })
        .collect();
    Ok(CalibrationReport {
        source: base.file.clone(),
        timing,
        params: params_out,
        targets: targets_out,
        initial_cost,
        final_cost: cost,
        iterations,
        evaluations: pb.evaluations,
        converged: stop != StopReason::MaxIterations,
        stop,
        underdetermined,
        sensitivities,
        condition_number,
    })
}
