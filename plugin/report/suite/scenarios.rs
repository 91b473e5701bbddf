//! One scenario of the suite: its run, figure and metrics.

use super::super::ReportError;
use super::{
    panels, predicted_zt, scenario, stiffness_loop, tracking_error, Environment, ImpedanceEstimate,
    LinePlot, Obstacle, PassivityObserver, Path, Profile, Scenario, ScenarioResult, Series,
    SuiteError, SuiteOptions, Timing, TraceRow,
};
use crate::output::{self, Batch, Staged};
use std::collections::BTreeMap;
use std::io::Write;
use std::path::PathBuf;

pub(super) fn stem(p: &Path) -> String {
    p.file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default()
}

pub(super) fn time_figure(path: &Path, name: &str, rows: &[TraceRow]) -> Result<(), SuiteError> {
    let every = (rows.len() / 2000).max(1);
    let pick = |f: &dyn Fn(&TraceRow) -> f64| -> Vec<(f64, f64)> {
        rows.iter().step_by(every).map(|r| (r.t_s, f(r))).collect()
    };
    let pos = LinePlot {
        title: format!("{name}: positions (cylinder coordinate)"),
        x_label: "t [s]".into(),
        y_label: "x [mm]".into(),
        series: vec![
            Series::dashed("hand x_h", pick(&|r| r.x_hand_m * 1e3)),
            Series::new("master x_m", pick(&|r| r.x_master_m * 1e3)),
            Series::new("slave x_s", pick(&|r| r.x_slave_m * 1e3)),
        ],
        log_x: false,
        log_y: false,
    };
    let forces = LinePlot {
        title: "felt force vs contact force".into(),
        x_label: "t [s]".into(),
        y_label: "force [N]".into(),
        series: vec![
            Series::new("felt f_hand", pick(&|r| r.f_hand_n)),
            Series::dashed("contact f_contact", pick(&|r| r.f_contact_n)),
        ],
        log_x: false,
        log_y: false,
    };
    let pressures = LinePlot {
        title: "chamber pressures (absolute)".into(),
        x_label: "t [s]".into(),
        y_label: "P [bar]".into(),
        series: vec![
            Series::new("master 1", pick(&|r| r.p_m1_pa * 1e-5)),
            Series::new("master 2", pick(&|r| r.p_m2_pa * 1e-5)),
            Series::dashed("slave 1", pick(&|r| r.p_s1_pa * 1e-5)),
            Series::dashed("slave 2", pick(&|r| r.p_s2_pa * 1e-5)),
        ],
        log_x: false,
        log_y: false,
    };
    panels(path, &[pos, forces, pressures], (1000, 1050))?;
    Ok(())
}

/// The multisine window: the last whole base periods after the fade-in plus one second.
pub(super) fn multisine_window(sc: &Scenario) -> Option<(Vec<f64>, f64, f64)> {
    let Profile::Multisine {
        components,
        start,
        fade,
        ..
    } = &sc.config.operator.profile
    else {
        return None;
    };
    let f0 = components
        .iter()
        .map(|c| c[0])
        .fold(f64::INFINITY, f64::min);
    let t_end = sc.config.duration;
    let settled = start + fade + 1.0;
    let n = ((t_end - settled) * f0).floor();
    if n < 1.0 {
        return None;
    }
    let freqs = components.iter().map(|c| c[0]).collect();
    Some((freqs, t_end - n / f0, t_end))
}

pub(super) fn plate(sc: &Scenario) -> Option<Environment> {
    sc.config.slave.obstacles.iter().find_map(|o| match o {
        Obstacle::SpringPlate(plate) => Some(Environment {
            stiffness: plate.stiffness,
            damping: plate.damping,
            mass: plate.mass.unwrap_or(0.1),
        }),
        _ => None,
    })
}

/// Runs the loaded scenario of `path`; its trace and summary (with [`SuiteOptions::traces`])
/// are staged in `batch`, renamed into place once the whole suite succeeded.
pub(super) fn run_one(
    path: &Path,
    sc: &Scenario,
    opts: &SuiteOptions,
    fig_dir: &Path,
    batch: &mut Batch,
) -> Result<ScenarioResult, SuiteError> {
    let name = stem(path);
    let r = scenario::run(sc, |_| {})?;
    let dt = sc.config.physics_step * (r.summary.steps as f64 / (r.trace.len() - 1) as f64);
    if opts.traces {
        // Temporaries in the output folder: `NAME/` is created only when the batch commits.
        let d = opts.out.join(&name);
        batch.write_in(&d.join("trace.csv"), &opts.out, |w| {
            scenario::trace::write_csv(w, &r.trace)
        })?;
        let text = serde_json::to_string_pretty(&r.summary)?;
        batch.write_in(&d.join("summary.json"), &opts.out, |w| {
            w.write_all(text.as_bytes())
        })?;
    }
    let figure = format!("{name}.png");
    // Staged as well: a later failure of another scenario leaves the old figure in place.
    let staged = Staged::in_dir(&fig_dir.join(&figure), &opts.out);
    time_figure(staged.temp_path(), &name, &r.trace)?;
    batch.push(staged);
    let (mut impedance, mut impedance_predicted) = (None, Vec::new());
    if let (Some((freqs, t0, t1)), Some(env), Some(c)) = (
        multisine_window(sc),
        plate(sc),
        sc.circuit.controllers.first(),
    ) {
        impedance = ImpedanceEstimate::from_trace(&r.trace, t0, t1, &freqs);
        let l = stiffness_loop(sc)?;
        let kp = if c.enabled { c.kp.value } else { 0.0 };
        impedance_predicted = predicted_zt(&l, &env, kp, c.ks.value, Timing::Sampled, &freqs)
            .iter()
            .map(|z| (z.re, z.im))
            .collect();
    }
    Ok(ScenarioResult {
        description: sc.config.description.clone().unwrap_or_default(),
        steady_ratio: r
            .summary
            .transparency_error
            .map(|_| r.summary.steady.f_hand_n / r.summary.steady.f_contact_n),
        tracking: tracking_error(&r.trace, 0.0, f64::INFINITY, 1e-3),
        master_port: PassivityObserver::master_port(&r.trace, dt),
        two_port: PassivityObserver::two_port(&r.trace, dt),
        summary: r.summary,
        figure,
        impedance,
        impedance_predicted,
        name,
    })
}

/// Refuses scenario file stems that would make two outputs of the suite one path (or a file the
/// folder of another): the reserved stems ([`output::RESERVED_SUITE_STEMS`]), and any whose
/// per-scenario outputs (`NAME/trace.csv`, `NAME/summary.json`, `figures/NAME.png`,
/// `figures/NAME_zt_over_ze.png`) meet the suite's own or another scenario's, checked on the
/// whole list of output paths before any work.
pub(super) fn check_output_paths(files: &[PathBuf]) -> Result<(), SuiteError> {
    let suite = "the suite's own outputs".to_string();
    let mut owner: BTreeMap<String, (String, bool)> = BTreeMap::new();
    let mut paths: Vec<(String, String, bool)> = ["suite.md", "summary.json"]
        .iter()
        .chain(&[
            "figures/felt_stiffness.png",
            "figures/zwidth_max_ks.png",
            "figures/zwidth_rendered_band.png",
        ])
        .map(|p| (p.to_string(), suite.clone(), true))
        .collect();
    paths.push(("figures".into(), suite.clone(), false));
    for f in files {
        let n = stem(f);
        let who = f.display().to_string();
        if output::RESERVED_SUITE_STEMS.contains(&n.as_str())
            || super::super::shard::parse_file_name(&n, "").is_some()
        {
            return Err(ReportError::input(
                who,
                format!("file name: `{n}` is reserved for the suite's own outputs"),
            ));
        }
        paths.push((n.clone(), who.clone(), false));
        for p in [
            format!("{n}/trace.csv"),
            format!("{n}/summary.json"),
            format!("figures/{n}.png"),
            format!("figures/{n}_zt_over_ze.png"),
        ] {
            paths.push((p, who.clone(), true));
        }
    }
    for (p, who, is_file) in paths {
        if let Some((other, other_file)) = owner.get(&p) {
            // One folder shared by two (`figures/`) is fine; a file twice, or file and folder, not.
            if *other_file || is_file {
                return Err(clash(&who, &p, other));
            }
            continue;
        }
        owner.insert(p, (who, is_file));
    }
    // A file that is a folder of another output (`summary.json` and `summary.json/trace.csv`).
    for (p, (who, _)) in &owner {
        let mut up = Path::new(p).parent();
        while let Some(d) = up.filter(|d| !d.as_os_str().is_empty()) {
            if let Some((other, true)) = owner.get(&d.to_string_lossy().into_owned()) {
                return Err(clash(who, p, other));
            }
            up = d.parent();
        }
    }
    Ok(())
}

fn clash(who: &str, path: &str, other: &str) -> SuiteError {
    ReportError::input(
        who.to_string(),
        format!("file name: its output `{path}` collides with an output of {other}"),
    )
}
