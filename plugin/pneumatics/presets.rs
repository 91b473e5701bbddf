//! Component specs with the `fpmc2013` values, and the paper's one-channel circuit, built in code.
//!
//! Every value and its source come from [`super::params::fpmc2013`] (docs/model.md §5 gives the
//! paper's numbers, `params.rs` the reason for each assumption), so a rig built here in code is
//! the rig the shipped URDF describes. Use them to attach the pneumatics to a Rapier world of
//! your own (`examples/own_rapier_world.rs`) or as a start to change single values:
//!
//! ```
//! use pneumatic_teleop::pneumatics::CircuitSpec;
//! let mut c = CircuitSpec::fpmc2013_channel("master_slide", "slave_slide");
//! c.lines.iter_mut().for_each(|l| l.length = 15.0); // 15 m lines [m]
//! assert!(c.validate().is_ok());
//! ```

use super::circuit::{
    CircuitSpec, CylinderSpec, LineLump, LineSpec, NodeSpec, ReservoirSpec, SensorKind, SensorSpec,
    StiffnessControllerSpec, ValveSpec,
};
use super::params::{fpmc2013, Source};
use super::{Gas, HandParams, SpoolParams, ValveParams};

impl ValveParams {
    /// The `fpmc2013` valve orifice: sonic conductance, critical and laminar ratios.
    pub fn fpmc2013() -> Self {
        let d = fpmc2013();
        Self {
            sonic_conductance: d.sonic_conductance.0,
            critical_ratio: d.critical_ratio.0,
            laminar_ratio: d.laminar_ratio.0,
            sources: [d.sonic_conductance.1, d.critical_ratio.1, d.laminar_ratio.1],
        }
    }
}

impl SpoolParams {
    /// The `fpmc2013` spool: `ω`, `ζ`, `K_v`, `u_max`.
    pub fn fpmc2013() -> Self {
        let d = fpmc2013();
        Self {
            natural_frequency: d.spool_natural_frequency.0,
            damping_ratio: d.spool_damping_ratio.0,
            gain: d.spool_gain.0,
            max_voltage: d.max_voltage.0,
            sources: [
                d.spool_natural_frequency.1,
                d.spool_damping_ratio.1,
                d.spool_gain.1,
                d.max_voltage.1,
            ],
        }
    }
}

impl HandParams {
    /// The `fpmc2013` hand: `m_h`, `B_h`, `k_h`.
    pub fn fpmc2013() -> Self {
        let d = fpmc2013();
        Self {
            mass: d.hand_mass.0,
            damping: d.hand_damping.0,
            stiffness: d.hand_stiffness.0,
            sources: [d.hand_mass.1, d.hand_damping.1, d.hand_stiffness.1],
        }
    }
}

impl CylinderSpec {
    /// An `fpmc2013` cylinder named `name` on the prismatic joint `joint`, chamber 1 at node
    /// `chamber1`, chamber 2 at node `chamber2`.
    pub fn fpmc2013(name: &str, joint: &str, chamber1: &str, chamber2: &str) -> Self {
        let d = fpmc2013();
        Self {
            name: name.into(),
            joint: joint.into(),
            chamber1: chamber1.into(),
            chamber2: chamber2.into(),
            area: d.area.0,
            dead_volume: d.dead_volume.0,
            friction: d.friction.0,
            stroke: d.stroke.0,
            sources: [d.area.1, d.dead_volume.1, d.friction.1, d.stroke.1],
        }
    }
}

impl LineSpec {
    /// An `fpmc2013` line (5 m, 4 mm) from node `from` to node `to`, its volume lumped at `to`.
    pub fn fpmc2013(name: &str, from: &str, to: &str) -> Self {
        let d = fpmc2013();
        Self {
            name: name.into(),
            from: from.into(),
            to: to.into(),
            length: d.line_length.0,
            diameter: d.line_diameter.0,
            lump: LineLump::To,
            sources: [d.line_length.1, d.line_diameter.1],
        }
    }
}

impl CircuitSpec {
    /// The paper's one-channel circuit (docs/model.md §1) on the prismatic joints `master_joint`
    /// and `slave_joint`: nodes `m1`, `m2`, `s1`, `s2`; cylinders `master` (m1, m2) and `slave`
    /// (s1, s2); cross-coupled lines `l1` (m1 → s2) and `l2` (m2 → s1) lumped at the slave end;
    /// valves `v1`, `v2` at the master between a 7.013 bar supply and ambient exhaust; position
    /// and pressure sensors; one cascaded stiffness controller `stiffness` with the paper's gains and
    /// `P_eq` solved from eq. 17 when the network is compiled.
    pub fn fpmc2013_channel(master_joint: &str, slave_joint: &str) -> Self {
        let d = fpmc2013();
        let node = |name: &str| NodeSpec {
            name: name.into(),
            extra_volume: 0.0,
            extra_volume_source: Source::Derived(
                "no extra volume: valve-to-chamber tubes neglected (docs/model.md)",
            ),
        };
        let valve = |name: &str, port: &str| ValveSpec {
            name: name.into(),
            port: port.into(),
            supply: "supply".into(),
            exhaust: "exhaust".into(),
            flow: ValveParams::fpmc2013(),
            spool: SpoolParams::fpmc2013(),
        };
        let sensor = |name: &str, kind: SensorKind| SensorSpec {
            name: name.into(),
            kind,
        };
        let position = |c: &str| SensorKind::Position { cylinder: c.into() };
        let pressure = |n: &str| SensorKind::Pressure { node: n.into() };
        Self {
            gas: Gas::default(),
            reservoirs: vec![
                ReservoirSpec {
                    name: "supply".into(),
                    pressure: d.supply_pressure.0,
                    pressure_source: d.supply_pressure.1.clone(),
                },
                ReservoirSpec {
                    name: "exhaust".into(),
                    pressure: d.ambient_pressure.0,
                    pressure_source: d.ambient_pressure.1.clone(),
                },
            ],
            nodes: vec![node("m1"), node("m2"), node("s1"), node("s2")],
            cylinders: vec![
                CylinderSpec::fpmc2013("master", master_joint, "m1", "m2"),
                CylinderSpec::fpmc2013("slave", slave_joint, "s1", "s2"),
            ],
            valves: vec![valve("v1", "m1"), valve("v2", "m2")],
            lines: vec![
                LineSpec::fpmc2013("l1", "m1", "s2"),
                LineSpec::fpmc2013("l2", "m2", "s1"),
            ],
            sensors: vec![
                sensor("xm", position("master")),
                sensor("xs", position("slave")),
                sensor("pm1", pressure("m1")),
                sensor("pm2", pressure("m2")),
            ],
            controllers: vec![StiffnessControllerSpec {
                name: "stiffness".into(),
                master_position: "xm".into(),
                slave_position: "xs".into(),
                pressures: ["pm1".into(), "pm2".into()],
                valves: ["v1".into(), "v2".into()],
                kp: d.kp.0,
                ks: d.ks.0,
                period: d.control_period.0,
                p_eq: None,
                area: None,
                enabled: true,
                sources: [
                    d.kp.1,
                    d.ks.1,
                    d.control_period.1,
                    Source::Derived("paper eq. 17, solved when the network is compiled"),
                ],
            }],
            initial_pressure: None,
        }
    }
}
