//! Component specs with the `fpmc2013` values, and the paper's one-channel circuit, built in code.
//!
//! Every value and its source come from the components' parameter tables (`PARAMS`, declared
//! beside each model; docs/model.md §5 gives the paper's numbers, each row's source the reason
//! for an assumption), gathered as the paper's set by [`fpmc2013`], so a rig built here in code
//! is the rig the shipped URDF describes. Use them to attach the pneumatics to a Rapier world of
//! your own (`examples/own_rapier_world.rs`) or as a start to change single values:
//!
//! ```
//! use pneumatic_teleop::pneumatics::CircuitSpec;
//! let mut c = CircuitSpec::fpmc2013_channel("master_slide", "slave_slide");
//! c.lines.iter_mut().for_each(|l| l.length.value = 15.0); // 15 m lines [m]
//! assert!(c.validate().is_ok());
//! ```

use super::circuit::{
    CircuitSpec, CylinderSpec, LineLump, LineModel, LineSpec, NodeSpec, ReservoirSpec, SensorKind,
    SensorSpec, StiffnessControllerSpec, ValveSpec,
};
use super::leakage::{CylinderLeakage, ValveImperfections};
use super::params::{Param, Source};
use super::seal_friction::SealFriction;
use super::thermal::ChamberThermal;
use super::{Gas, HandParams, SpoolParams, ValveParams};

/// The `fpmc2013` parameter set: defaults for every element kind, each with its source.
///
/// The defaults are the rows of the components' parameter tables (`PARAMS` of each spec: the
/// rig loader uses them wherever the URDF extension element does not give a value); this
/// gathers them by the names of the paper's set (module table in [`super::params`]).
pub fn fpmc2013() -> Fpmc2013 {
    Fpmc2013::default()
}

/// The `fpmc2013` defaults. All SI.
#[derive(Clone, Debug)]
pub struct Fpmc2013 {
    /// Piston area \[m²\].
    pub area: Param,
    /// Stroke \[m\].
    pub stroke: Param,
    /// Dead volume per chamber \[m³\].
    pub dead_volume: Param,
    /// Viscous friction [N·s/m].
    pub friction: Param,
    /// Piston assembly mass \[kg\] (goes into the URDF rod link's inertial).
    pub piston_mass: Param,
    /// Line length \[m\].
    pub line_length: Param,
    /// Line inner diameter \[m\].
    pub line_diameter: Param,
    /// Supply pressure, absolute \[Pa\].
    pub supply_pressure: Param,
    /// Exhaust / ambient pressure, absolute \[Pa\].
    pub ambient_pressure: Param,
    /// Sonic conductance [m³/(Pa·s)].
    pub sonic_conductance: Param,
    /// Critical pressure ratio [-].
    pub critical_ratio: Param,
    /// Laminar-region pressure-ratio width of the regularised valve flow [-].
    pub laminar_ratio: Param,
    /// Spool natural frequency [rad/s].
    pub spool_natural_frequency: Param,
    /// Spool damping ratio [-].
    pub spool_damping_ratio: Param,
    /// Valve gain [1/V].
    pub spool_gain: Param,
    /// Valve input voltage limit \[V\].
    pub max_voltage: Param,
    /// Inner gain `K_p` [V/Pa].
    pub kp: Param,
    /// Outer gain `K_s` [N/m].
    pub ks: Param,
    /// Control period \[s\].
    pub control_period: Param,
    /// Hand mass \[kg\].
    pub hand_mass: Param,
    /// Hand damping [N·s/m].
    pub hand_damping: Param,
    /// Hand stiffness [N/m].
    pub hand_stiffness: Param,
}

impl Default for Fpmc2013 {
    fn default() -> Self {
        let cylinder = CylinderSpec::fpmc2013("", "", "", "");
        let line = LineSpec::fpmc2013("", "", "");
        let (flow, spool, hand) = (
            ValveParams::fpmc2013(),
            SpoolParams::fpmc2013(),
            HandParams::fpmc2013(),
        );
        let controller = fpmc2013_controller();
        Self {
            area: cylinder.area,
            stroke: cylinder.stroke,
            dead_volume: cylinder.dead_volume,
            friction: cylinder.friction,
            piston_mass: Param::new(
                0.2,
                Source::Assumption(
                    "0.2 kg piston, rod and end effector of a 23 mm-bore low-friction glass cylinder \
                     (Airpot class, paper ref. [12]); the paper gives none",
                ),
            ),
            line_length: line.length,
            line_diameter: line.diameter,
            supply_pressure: supply_pressure(),
            ambient_pressure: ReservoirSpec::with_defaults(String::new()).pressure,
            sonic_conductance: flow.sonic_conductance,
            critical_ratio: flow.critical_ratio,
            laminar_ratio: flow.laminar_ratio,
            spool_natural_frequency: spool.natural_frequency,
            spool_damping_ratio: spool.damping_ratio,
            spool_gain: spool.gain,
            max_voltage: spool.max_voltage,
            kp: controller.kp,
            ks: controller.ks,
            control_period: controller.period,
            hand_mass: hand.mass,
            hand_damping: hand.damping,
            hand_stiffness: hand.stiffness,
        }
    }
}

/// The `fpmc2013` supply pressure \[Pa\] absolute (a reservoir's table default is ambient).
fn supply_pressure() -> Param {
    Param::new(
        701_325.0,
        Source::Assumption(
            "6 bar gauge = 7.013 bar absolute, the nominal working pressure of industrial \
             compressed air and of proportional valves of this size (e.g. Festo MPYE); the \
             paper gives none",
        ),
    )
}

/// The paper's controller `stiffness` on the sensors and valves of
/// [`CircuitSpec::fpmc2013_channel`], its gains and period the table defaults, `P_eq` solved.
fn fpmc2013_controller() -> StiffnessControllerSpec {
    StiffnessControllerSpec::with_defaults(
        "stiffness".into(),
        "xm".into(),
        "xs".into(),
        ["pm1".into(), "pm2".into()],
        ["v1".into(), "v2".into()],
        // Solved from valve 1's parameters (paper eq. 17) when the network compiles.
        None,
        None,
        true,
    )
}

impl ValveParams {
    /// The `fpmc2013` valve orifice: sonic conductance, critical and laminar ratios (the
    /// table's defaults).
    pub fn fpmc2013() -> Self {
        Self::with_defaults()
    }
}

impl SpoolParams {
    /// The `fpmc2013` spool: `ω`, `ζ`, `K_v`, `u_max` (the table's defaults).
    pub fn fpmc2013() -> Self {
        Self::with_defaults()
    }
}

impl HandParams {
    /// The `fpmc2013` hand: `m_h`, `B_h`, `k_h` (the table's defaults).
    pub fn fpmc2013() -> Self {
        Self::with_defaults()
    }
}

impl ValveSpec {
    /// An ideal `fpmc2013` valve named `name` on node `port`, fed from reservoir `supply` and
    /// venting to reservoir `exhaust`.
    pub fn fpmc2013(name: &str, port: &str, supply: &str, exhaust: &str) -> Self {
        Self {
            name: name.into(),
            port: port.into(),
            supply: supply.into(),
            exhaust: exhaust.into(),
            flow: ValveParams::fpmc2013(),
            spool: SpoolParams::fpmc2013(),
            imperfections: ValveImperfections::none(),
        }
    }
}

impl CylinderSpec {
    /// An `fpmc2013` cylinder named `name` on the prismatic joint `joint`, chamber 1 at node
    /// `chamber1`, chamber 2 at node `chamber2`.
    pub fn fpmc2013(name: &str, joint: &str, chamber1: &str, chamber2: &str) -> Self {
        Self::with_defaults(
            name.into(),
            joint.into(),
            chamber1.into(),
            chamber2.into(),
            CylinderLeakage::none(),
            SealFriction::none(),
            ChamberThermal::Isothermal,
        )
    }
}

impl LineSpec {
    /// An `fpmc2013` line (5 m, 4 mm) from node `from` to node `to`, its volume lumped at `to`.
    pub fn fpmc2013(name: &str, from: &str, to: &str) -> Self {
        Self::with_defaults(
            name.into(),
            from.into(),
            to.into(),
            LineLump::To,
            1,
            LineModel::Lumped,
        )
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
        let node = |name: &str| NodeSpec {
            name: name.into(),
            // Not the table's default source (that one says "given", for rig files).
            extra_volume: Param::new(
                0.0,
                Source::Derived(
                    "no extra volume: valve-to-chamber tubes neglected (docs/model.md)",
                ),
            ),
        };
        let valve = |name: &str, port: &str| ValveSpec::fpmc2013(name, port, "supply", "exhaust");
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
                    pressure: supply_pressure(),
                    ..ReservoirSpec::with_defaults("supply".into())
                },
                ReservoirSpec::with_defaults("exhaust".into()),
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
            controllers: vec![fpmc2013_controller()],
            initial_pressure: None,
        }
    }
}

impl LineSpec {
    /// Sets the number of lumped segments (1 = the paper's single element).
    #[must_use]
    pub fn segments(mut self, n: usize) -> Self {
        self.segments = n;
        self
    }

    /// Makes the line distributed ([`crate::pneumatics::line_distributed`]), built for the band
    /// up to `max_frequency` \[Hz\], its segment count from that band (`segments(0)`); set
    /// `segments` after this to fix it instead.
    #[must_use]
    pub fn distributed(mut self, max_frequency: f64) -> Self {
        self.model = LineModel::Distributed {
            max_frequency: Param::new(max_frequency, Source::Code),
        };
        self.segments = 0;
        self
    }

    /// Sets where the line's volume is lumped.
    #[must_use]
    pub fn lump(mut self, lump: LineLump) -> Self {
        self.lump = lump;
        self
    }
}

impl StiffnessControllerSpec {
    /// Sets the bias pressure `P_eq` \[Pa\] absolute instead of solving paper eq. 17.
    #[must_use]
    pub fn p_eq(mut self, p_eq: f64) -> Self {
        self.p_eq = Some(Param::new(p_eq, Source::Code));
        self
    }
}

impl CircuitSpec {
    /// Sets every line's length \[m\] (the paper's rig varies 5–15 m).
    #[must_use]
    pub fn line_length(mut self, length: f64) -> Self {
        for l in &mut self.lines {
            l.length = Param::new(length, Source::Code);
        }
        self
    }

    /// Sets every controller's outer stiffness gain `K_s` \[N/m\].
    #[must_use]
    pub fn stiffness_gain(mut self, ks: f64) -> Self {
        for c in &mut self.controllers {
            c.ks = Param::new(ks, Source::Code);
        }
        self
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn setters_change_the_value_and_record_code_as_source() {
        let c = CylinderSpec::fpmc2013("m", "j", "a", "b")
            .area(3e-4)
            .friction(1.0);
        assert_eq!(c.area, Param::new(3e-4, Source::Code));
        assert_eq!(c.friction.value, 1.0);
        // Untouched fields keep the fpmc2013 value and its paper source.
        assert_eq!(c.stroke, fpmc2013().stroke);
        let circuit = CircuitSpec::fpmc2013_channel("a", "b").line_length(15.0);
        assert!(circuit.lines.iter().all(|l| l.length.value == 15.0));
        assert!(circuit.validate().is_ok());
    }
}
