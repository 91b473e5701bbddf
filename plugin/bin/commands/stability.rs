//! `stability`: the phase-margin map over `(K_p, K_s)`.

use super::linearize::print_band;
use crate::{check_out, parse_shard, progress_bar, scenario_or_rig, write_shard_part, Res};
use pneumatic_teleop::analysis::{self, Timing};
use pneumatic_teleop::pneumatics::controller::{MAX_KP, MAX_KS};
use pneumatic_teleop::report::shard::check_count;
use pneumatic_teleop::scenario::provenance::Provenance;
use std::path::Path;

/// The grid flags' upper bounds in their command-line units: the controller table's
/// [`MAX_KP`] [V/Pa] in V/bar and [`MAX_KS`] [N/m] in N/mm (the same bounds as a rig file or an
/// override).
const KP_MAX_V_PER_BAR: f64 = MAX_KP * 1e5;
/// See [`KP_MAX_V_PER_BAR`].
const KS_MAX_N_PER_MM: f64 = MAX_KS * 1e-3;

/// Parses `MIN:MAX:N` (N ≥ 2: the map's contour plot needs two points per axis), with MAX at
/// most `max` (`unit`: the flag's unit, for the message).
pub(crate) fn parse_range(
    s: &str,
    what: &str,
    max: f64,
    unit: &str,
) -> Result<(f64, f64, usize), String> {
    let parts: Vec<&str> = s.split(':').collect();
    let bad =
        || format!("--{what} {s:?}: expected MIN:MAX:N (2 <= N <= 10000, MIN < MAX, finite, > 0)");
    if parts.len() != 3 {
        return Err(bad());
    }
    let lo: f64 = parts[0].trim().parse().map_err(|_| bad())?;
    let hi: f64 = parts[1].trim().parse().map_err(|_| bad())?;
    let n: usize = parts[2].trim().parse().map_err(|_| bad())?;
    if !(lo.is_finite() && hi.is_finite() && lo > 0.0 && hi > lo && (2..=10_000).contains(&n)) {
        return Err(bad());
    }
    if hi > max {
        return Err(format!(
            "--{what} {s:?}: MAX {hi:e} {unit} is above the controller's bound {max:e} {unit} \
             (pneumatics::controller::MAX_{})",
            what.to_uppercase()
        ));
    }
    Ok((lo, hi, n))
}

pub(crate) fn stability(
    path: &Path,
    kp: &str,
    ks: &str,
    out: &Path,
    (timing, refine): (Timing, Option<usize>),
    shard: Option<&str>,
) -> Res {
    let shard = parse_shard(shard)?;
    let (kp_lo, kp_hi, kp_n) = parse_range(kp, "kp", KP_MAX_V_PER_BAR, "V/bar")?;
    let (ks_lo, ks_hi, ks_n) = parse_range(ks, "ks", KS_MAX_N_PER_MM, "N/mm")?;
    let sc = scenario_or_rig(path)?;
    // Before any work: the shard count against the rows, and what the shard reads.
    let provenance = match shard {
        Some(s) => {
            check_count(s.count, kp_n, "K_p rows")?;
            let mut p = Provenance::new(format!(
                "command=stability kp={kp} ks={ks} timing={timing:?}"
            ));
            p.add_scenario(&path.display().to_string(), path, &sc)?;
            Some(p)
        }
        None => None,
    };
    // The output folder before any work (after the shard count: a refused count writes
    // nothing, not even the folder).
    check_out("--out", out)?;
    let (sc, band) = analysis::line_band::resolve(&sc, timing)?;
    if let Some(b) = &band {
        print_band(b);
    }
    let l = analysis::stiffness_loop(&sc)?;
    // Command line: V/bar and N/mm; model: V/Pa and N/m.
    let kps: Vec<f64> = analysis::map::linspace(kp_lo, kp_hi, kp_n)
        .iter()
        .map(|v| v * 1e-5)
        .collect();
    let kss: Vec<f64> = analysis::map::linspace(ks_lo, ks_hi, ks_n)
        .iter()
        .map(|v| v * 1e3)
        .collect();
    let bar = std::sync::Mutex::new(progress_bar());
    let t0 = std::time::Instant::now();
    let rows: Vec<usize> = match shard {
        Some(s) => analysis::map::shard_rows(kps.len(), s.index, s.count),
        None => (0..kps.len()).collect(),
    };
    let my_kps: Vec<f64> = rows.iter().map(|&i| kps[i]).collect();
    let map = analysis::map::phase_margin_map(&l, &my_kps, &kss, timing, &|f| {
        if let Ok(mut b) = bar.lock() {
            b(f)
        }
    });
    let wall = t0.elapsed().as_secs_f64();
    let ctrl = &l.plant.network.controllers()[l.controller];
    if let Some(s) = shard {
        let part = analysis::map::MapPart {
            shard: s.index,
            count: s.count,
            provenance: provenance.unwrap_or_else(|| Provenance::new("")),
            kps: kps.clone(),
            kss: kss.clone(),
            operating_point: (ctrl.kp, ctrl.ks),
            source: sc.file.clone(),
            sampled: timing == Timing::Sampled,
            rows: rows.into_iter().zip(map).collect(),
        };
        let path = write_shard_part(out, "stability-", &s, &part)?;
        println!(
            "shard {}/{}: {} rows in {wall:.3} s",
            s.index,
            s.count,
            part.rows.len()
        );
        println!("wrote                 {}", path.display());
        return Ok(());
    }
    let stable = analysis::map::stable_count(&map);
    println!(
        "map                   {} x {} points in {:.3} s ({} stable)",
        kp_n, ks_n, wall, stable
    );
    let refine = refine.unwrap_or_else(|| default_refine(wall / (kp_n * ks_n) as f64));
    let bar = std::sync::Mutex::new(progress_bar());
    let t0 = std::time::Instant::now();
    let contours = analysis::map::map_contours(
        &l,
        &map,
        timing,
        &analysis::map::MAP_LEVELS_DEG,
        refine,
        &|f| {
            if let Ok(mut b) = bar.lock() {
                b(f)
            }
        },
    )?;
    print_contours(&contours, refine, t0.elapsed().as_secs_f64());
    write_map(out, &map, &contours, (ctrl.kp, ctrl.ks), &sc.file, timing)?;
    Ok(())
}

/// Map points costlier than this \[s\] get no contour refinement unless `--refine` asks: the
/// refinement costs ≈ 5× the map's evaluations at 20 halvings (12 336 on the default 50×50
/// lumped map), minutes on a distributed rig's 36 ms points.
const REFINE_POINT_COST_S: f64 = 5e-3;

/// The halvings when `--refine` is not given, for map points of `per_point` \[s\] each;
/// prints which it chose.
pub(crate) fn default_refine(per_point: f64) -> usize {
    if per_point < REFINE_POINT_COST_S {
        analysis::map::MAP_HALVINGS
    } else {
        println!(
            "contours              interpolated on the grid: a map point costs {:.1} ms \
             (`--refine N` locates them with N closed-loop evaluations per crossed edge)",
            per_point * 1e3
        );
        0
    }
}

/// One line on what locating the contours cost.
pub(crate) fn print_contours(c: &analysis::map::MapContours, refine: usize, wall: f64) {
    let crossed = |c: &analysis::contour::Contour| c.lines.len();
    println!(
        "contours              {} halvings per crossed edge: {} evaluations in {wall:.3} s \
         ({} boundary lines, {} iso-lines, {} edges refused as jumps or undefined)",
        refine,
        c.evaluations(),
        crossed(&c.boundary),
        c.iso.iter().map(|(_, c)| crossed(c)).sum::<usize>(),
        c.iso.iter().map(|(_, c)| c.refused).sum::<usize>(),
    );
}

/// Writes `stability.csv`, `contours.csv` and `stability.png` of `map` into `out`.
pub(crate) fn write_map(
    out: &Path,
    map: &[Vec<analysis::map::MapPoint>],
    contours: &analysis::map::MapContours,
    op: (f64, f64),
    source: &str,
    timing: Timing,
) -> Res {
    // The CSVs staged, the figure drawn (its errors before any file is in place), then the
    // CSVs renamed.
    let csv = out.join("stability.csv");
    let lines = out.join("contours.csv");
    let mut batch = pneumatic_teleop::output::Batch::new();
    batch.write(&csv, |w| analysis::export::write_map_csv_to(w, map))?;
    batch.write(&lines, |w| {
        analysis::export::write_contours_csv_to(w, contours)
    })?;
    let png = out.join("stability.png");
    pneumatic_teleop::report::map_figure::plot_map(&png, map, contours, op, source, timing)?;
    batch.commit()?;
    println!(
        "wrote                 {}, {} and {}",
        csv.display(),
        lines.display(),
        png.display()
    );
    Ok(())
}
