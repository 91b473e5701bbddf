//! The design's metrics: [`crate::analysis::metrics`] (their table, units and limitations), on
//! the linear model the optimiser builds for a design (its line band chosen first).

use crate::analysis;
pub use crate::analysis::metrics::{
    evaluate_on, felt_error, Metric, MetricContext, ZWIDTH_CAP_N_PER_MM,
};
use crate::scenario::Scenario;

/// The values of `metrics` for scenario `sc` (a design applied), in their units
/// ([`evaluate_on`]): the rig's line band resolved for `ctx.timing`
/// ([`analysis::line_band::resolve`]), then its stiffness loop. Errors only when the model
/// cannot be built.
pub fn evaluate(
    sc: &Scenario,
    metrics: &[Metric],
    ctx: &MetricContext,
) -> Result<Vec<f64>, analysis::AnalysisError> {
    let (sc, _) = analysis::line_band::resolve(sc, ctx.timing)?;
    let l = analysis::stiffness_loop(&sc)?;
    Ok(evaluate_on(&sc, &l, metrics, ctx))
}
