//! `reproduce`: every claim of the paper recomputed into reproduction.md.

use crate::{check_out, Res};
use pneumatic_teleop::analysis::Timing;
use pneumatic_teleop::scenario::Scenario;
use std::path::Path;

pub(crate) fn reproduce(out: &Path) -> Res {
    use pneumatic_teleop::analysis::calibrate;
    use pneumatic_teleop::report::reproduce;
    check_out("--out", out)?;
    let figs = out.join("figures");
    let t0 = std::time::Instant::now();
    let mut say = |what: &str| eprintln!("[{:6.1} s] {what}", t0.elapsed().as_secs_f64());
    let doc = reproduce::compute("documented", &Default::default(), &figs, "", &mut say)?;
    // Calibrated set: the supply pressure (unknown in the paper; it sets P_eq by eq. 17)
    // fitted to the paper's open-loop stiffness 0.29 N/mm. Fitting supply and dead volume to
    // both paper targets (0.29 N/mm and 80°) drives the dead volume to its bound (0): this
    // model cannot reach 80° through the volumes, so the margin is left as an outcome.
    say("calibration");
    let base = Scenario::default_wall()?;
    let fit = ["reservoir.supply.pressure".to_string()];
    let targets: Vec<_> = calibrate::paper_targets()
        .into_iter()
        .filter(|t| t.metric == calibrate::Metric::PassiveStiffness)
        .collect();
    let cal = calibrate::calibrate(&base, &fit, &targets, Timing::Sampled);
    let md = match &cal {
        Ok(rep) => {
            let set: reproduce::ParamSet = rep
                .params
                .iter()
                .map(|p| (p.name.clone(), p.value))
                .collect();
            let c = reproduce::compute("calibrated", &set, &figs, "calibrated_", &mut say)?;
            let how = format!(
                "supply pressure fitted by least squares to the paper's open-loop stiffness \
                 0.29 N/mm (`pneumatic-teleop calibrate --fit reservoir.supply.pressure \
                 --target passive_stiffness_n_per_mm=0.29`, {} iterations, final cost {:.2e}, \
                 converged: {}). Fitting supply pressure and dead volume to both 0.29 N/mm and \
                 80° drives the dead volume to its lower bound (0) and still ends at ≈ 72°: \
                 with this model the two figures are not jointly reachable through the volumes",
                rep.iterations, rep.final_cost, rep.converged
            );
            let mut md = reproduce::markdown(&doc, Some((&c, &how)), "figures");
            md.push_str("\n## Calibration report\n\n");
            md.push_str(&rep.to_markdown());
            md
        }
        Err(e) => {
            let mut md = reproduce::markdown(&doc, None, "figures");
            md.push_str(&format!(
                "\n## Calibration\n\nThe calibration failed: {e}\n"
            ));
            md
        }
    };
    let exp = reproduce::identify(&mut say)?;
    let md = md + &reproduce::experiment_markdown(&exp);
    let path = out.join("reproduction.md");
    pneumatic_teleop::output::write_bytes(&path, md)?;
    println!(
        "wrote                 {} and {}",
        path.display(),
        figs.display()
    );
    Ok(())
}
