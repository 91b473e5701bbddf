//! The suite report: its figures and Markdown.

use super::{
    bode_plot, line_plot, FeltPoint, LinePlot, Path, Series, StiffnessRanges, SuiteError,
    SuiteReport,
};
use std::fmt::Write;

#[expect(
    clippy::too_many_lines,
    reason = "one figure after another for one scenario, each a self-contained plot call"
)]
pub(super) fn write_figures(r: &SuiteReport, dir: &Path) -> Result<(), SuiteError> {
    for s in &r.scenarios {
        let (Some(est), false) = (&s.impedance, s.impedance_predicted.is_empty()) else {
            continue;
        };
        let meas_mag: Vec<(f64, f64)> =
            est.points.iter().map(|p| (p.freq_hz, p.ratio_db)).collect();
        let meas_ph: Vec<(f64, f64)> = est
            .points
            .iter()
            .map(|p| (p.freq_hz, p.ratio_phase_deg))
            .collect();
        let pred: Vec<(f64, f64, f64)> = est
            .points
            .iter()
            .zip(&s.impedance_predicted)
            .map(|(p, z)| {
                let q = nalgebra::Complex::new(z.0, z.1) / p.ze();
                (p.freq_hz, 20.0 * q.norm().log10(), q.arg().to_degrees())
            })
            .collect();
        bode_plot(
            &dir.join(format!("{}_zt_over_ze.png", s.name)),
            &format!("{}: transmitted impedance Z_t/Z_e", s.name),
            "|Z_t/Z_e| [dB]",
            vec![
                (
                    "measured (multisine, Rapier)".into(),
                    meas_mag,
                    meas_ph,
                    false,
                ),
                (
                    "linear model".into(),
                    pred.iter().map(|p| (p.0, p.1)).collect(),
                    pred.iter().map(|p| (p.0, p.2)).collect(),
                    true,
                ),
            ],
            (1000, 800),
        )?;
    }
    if !r.felt.is_empty() {
        let pick = |on: bool, f: &dyn Fn(&FeltPoint) -> f64| -> Vec<(f64, f64)> {
            r.felt
                .iter()
                .filter(|p| p.controller == on)
                .map(|p| (p.k_env_n_per_m * 1e-3, f(p) * 1e-3))
                .collect()
        };
        line_plot(
            &dir.join("felt_stiffness.png"),
            &LinePlot {
                title: "felt stiffness against a spring plate".into(),
                x_label: "environment stiffness K_e [N/mm]".into(),
                y_label: "felt stiffness [N/mm]".into(),
                series: vec![
                    Series::new("controller on, simulated", pick(true, &|p| p.felt_n_per_m)),
                    Series::dashed(
                        "controller on, K_s·K_e/(K_s+K_e)",
                        pick(true, &|p| p.series_n_per_m),
                    ),
                    Series::new("passive, simulated", pick(false, &|p| p.felt_n_per_m)),
                    Series::dashed(
                        "passive, K_gas·K_e/(K_gas+K_e)",
                        pick(false, &|p| p.series_n_per_m),
                    ),
                ],
                log_x: true,
                log_y: true,
            },
            (1000, 600),
        )?;
    }
    if !r.zwidth.is_empty() {
        let series = r
            .zwidth
            .iter()
            .map(|z| {
                Series::new(
                    format!("{} m lines", z.line_length_m),
                    z.max_ks
                        .iter()
                        .filter(|(k, _)| *k > 0.0 && k.is_finite())
                        .map(|(k, ks)| (k * 1e-3, ks * 1e-3))
                        .collect(),
                )
            })
            .collect();
        line_plot(
            &dir.join("zwidth_max_ks.png"),
            &LinePlot {
                title: "largest stable K_s against an environment spring (K_p = 2.9 V/bar)".into(),
                x_label: "environment stiffness K_e [N/mm]".into(),
                y_label: "largest stable K_s [N/mm]".into(),
                series,
                log_x: true,
                log_y: false,
            },
            (1000, 600),
        )?;
    }
    if !r.rendered.is_empty() {
        line_plot(
            &dir.join("zwidth_rendered_band.png"),
            &LinePlot {
                title: "impedance rendered at the master, 5 m, paper gains".into(),
                x_label: "frequency [Hz]".into(),
                y_label: "|Z_t| [N·s/m]".into(),
                series: vec![
                    Series::new(
                        "slave held (upper edge)",
                        r.rendered.iter().map(|p| (p.0, p.2)).collect(),
                    ),
                    Series::new(
                        "slave free (lower edge)",
                        r.rendered.iter().map(|p| (p.0, p.1)).collect(),
                    ),
                ],
                log_x: true,
                log_y: true,
            },
            (1000, 600),
        )?;
    }
    Ok(())
}

pub(super) fn fmt_k(k: f64) -> String {
    if k.is_infinite() {
        "rigid".into()
    } else if k == 0.0 {
        "free".into()
    } else {
        format!("{:.3}", k * 1e-3)
    }
}

pub(super) fn ranges_text(r: &StiffnessRanges) -> String {
    let mut s: Vec<String> = r
        .stable
        .iter()
        .map(|(a, b)| format!("{}–{} N/mm", fmt_k(*a), fmt_k(*b)))
        .collect();
    if s.is_empty() {
        s.push("none of 0.01–10⁴ N/mm".into());
    }
    format!(
        "{}; free slave {}, rigid wall {}",
        s.join(", "),
        if r.free { "stable" } else { "unstable" },
        if r.rigid { "stable" } else { "unstable" }
    )
}

/// The report as markdown (figures under `figures/`).
#[expect(
    clippy::too_many_lines,
    reason = "straight-line report text, its sections in document order"
)]
pub fn markdown(r: &SuiteReport) -> String {
    let mut m = String::new();
    let _ = writeln!(m, "# Contact-scenario suite\n");
    let _ = writeln!(
        m,
        "Generated by `pneumatic-teleop suite`. Every scenario of the folder, run headlessly on \
         the Rapier rig; SI units, pressures absolute, forces positive along +x. *Felt* is the \
         hand's force on the master rod, *contact* the end effector's force on the environment. \
         Steady values are means over the last 10 % of each run; tracking error is \
         `x_m − x_s` (at rest: both pistons slower than 1 mm/s); *E_min* is the lowest energy \
         the operator has put into the master port (passivity observer, ≥ 0 for a passive port \
         started at rest).\n"
    );
    let _ = writeln!(
        m,
        "| scenario | bounded | felt [N] | contact [N] | felt/contact | mean abs / RMS / at rest error [mm] | E_min [J] | real-time factor |"
    );
    let _ = writeln!(m, "|---|---|---|---|---|---|---|---|");
    for s in &r.scenarios {
        let t = &s.tracking;
        let _ = writeln!(
            m,
            "| `{}` | {} | {:.4} | {:.4} | {} | {:.3} / {:.3} / {} | {:.2e} | {:.1} |",
            s.name,
            if s.summary.bounded { "yes" } else { "**no**" },
            s.summary.steady.f_hand_n,
            s.summary.steady.f_contact_n,
            s.steady_ratio
                .map_or("—".to_string(), |x| format!("{x:.5}")),
            t.mean_abs_m * 1e3,
            t.rms_m * 1e3,
            if t.at_rest_mean_abs_m.is_finite() {
                format!("{:.3}", t.at_rest_mean_abs_m * 1e3)
            } else {
                "—".into()
            },
            s.master_port.min_energy_j,
            s.summary.real_time_factor
        );
    }
    let _ = writeln!(m);
    for s in &r.scenarios {
        let _ = writeln!(m, "## `{}`\n\n{}\n", s.name, s.description);
        let _ = writeln!(
            m,
            "Peak contact {:.3} N, first contact at {}, operator energy {:.4} J (min {:.2e} J), two-port energy {:.4} J (min {:.2e} J), pressures {:.3}–{:.3} bar.\n",
            s.summary.peak_contact_n,
            s.summary
                .first_contact_s
                .map_or("—".to_string(), |t| format!("{t:.3} s")),
            s.master_port.energy_j,
            s.master_port.min_energy_j,
            s.two_port.energy_j,
            s.two_port.min_energy_j,
            s.summary.min_pressure_pa * 1e-5,
            s.summary.max_pressure_pa * 1e-5
        );
        if s.master_port.min_energy_j < -1e-3 * s.master_port.throughput_j {
            let _ = writeln!(
                m,
                "The master port returned more energy than it received (E_min < 0): the port \
                 is active here, or energy was stored in the gas by the controller before it \
                 was switched off and is returned to the hand (a passive port only guarantees \
                 E ≥ −E_stored).\n"
            );
        }
        let _ = writeln!(m, "![{}](figures/{})\n", s.name, s.figure);
        if let Some(est) = &s.impedance {
            let _ = writeln!(
                m,
                "Transmitted impedance over [{:.1}, {:.1}) s (Lawrence 1993), measured against the linear model:\n",
                est.t0_s, est.t1_s
            );
            let _ = writeln!(
                m,
                "| f [Hz] | \\|Z_t\\| measured [N·s/m] | \\|Z_t\\| linear | \\|Z_e\\| measured | \\|Z_t/Z_e\\| [dB] | phase [deg] |"
            );
            let _ = writeln!(m, "|---|---|---|---|---|---|");
            for (p, z) in est.points.iter().zip(&s.impedance_predicted) {
                let _ = writeln!(
                    m,
                    "| {} | {:.3} | {:.3} | {:.3} | {:.2} | {:.1} |",
                    p.freq_hz,
                    p.zt().norm(),
                    nalgebra::Complex::new(z.0, z.1).norm(),
                    p.ze().norm(),
                    p.ratio_db,
                    p.ratio_phase_deg
                );
            }
            let _ = writeln!(m, "\n![Z_t/Z_e](figures/{}_zt_over_ze.png)\n", s.name);
        }
    }
    if !r.felt.is_empty() {
        let _ = writeln!(m, "## Felt stiffness against environment stiffness\n");
        let _ = writeln!(
            m,
            "Spring plate, force holds on the master rod; felt = ΔF_hand/Δx_m between the holds. \
             Expected: transmission and environment in series, `K_t·K_e/(K_t + K_e)`, with \
             `K_t = K_s` (controller) or the trapped-gas spring (passive), both from the linear \
             model.\n"
        );
        let _ = writeln!(
            m,
            "| K_e [N/mm] | controller | felt [N/mm] | series [N/mm] | error |"
        );
        let _ = writeln!(m, "|---|---|---|---|---|");
        for p in &r.felt {
            let _ = writeln!(
                m,
                "| {:.1} | {} | {:.4} | {:.4} | {:+.2} % |",
                p.k_env_n_per_m * 1e-3,
                if p.controller { "on" } else { "off" },
                p.felt_n_per_m * 1e-3,
                p.series_n_per_m * 1e-3,
                100.0 * (p.felt_n_per_m / p.series_n_per_m - 1.0)
            );
        }
        let _ = writeln!(m, "\n![felt stiffness](figures/felt_stiffness.png)\n");
    }
    if !r.zwidth.is_empty() {
        let _ = writeln!(m, "## Z-width\n");
        let _ = writeln!(
            m,
            "Linear model, sampled controller, hand holding the master (k_h, B_h), slave against \
             an environment spring; the largest `K_s` below which every gain is stable (Colgate \
             & Brown 1994), at K_p = 2.9 V/bar.\n"
        );
        // The table shows the free slave, whole decades of K_e and the rigid wall; the figure
        // shows the whole grid.
        let shown =
            |k: f64| !k.is_finite() || k == 0.0 || (k.log10() - k.log10().round()).abs() < 1e-9;
        let mut head = "| line |".to_string();
        let mut rule = "|---|".to_string();
        for (k, _) in r.zwidth[0].max_ks.iter().filter(|(k, _)| shown(*k)) {
            let _ = write!(head, " K_e {} |", fmt_k(*k));
            rule.push_str("---|");
        }
        let _ = writeln!(m, "{head}\n{rule}");
        for z in &r.zwidth {
            let mut row = format!("| {} m |", z.line_length_m);
            for (_, ks) in z.max_ks.iter().filter(|(k, _)| shown(*k)) {
                let _ = write!(row, " {:.3} |", ks * 1e-3);
            }
            let _ = writeln!(m, "{row}");
        }
        let _ = writeln!(
            m,
            "\n(largest stable K_s in N/mm; K_e in N/mm.) Against stiff environments (K_e above \
             about 7 N/mm, the wall included) longer lines lower the stable gain, as the paper \
             expects; against soft ones and in free motion they raise it, because the longer \
             line damps the slave's gas-spring mode.\n"
        );
        for z in &r.zwidth {
            let _ = writeln!(
                m,
                "- {} m: stable environments at the paper's gains: {}; at 2.5 × K_s: {}.",
                z.line_length_m,
                ranges_text(&z.ranges_paper_gains),
                ranges_text(&z.ranges_high_gain)
            );
        }
        let _ = writeln!(
            m,
            "\n![Z-width](figures/zwidth_max_ks.png)\n\n![rendered band](figures/zwidth_rendered_band.png)\n"
        );
    }
    m
}
