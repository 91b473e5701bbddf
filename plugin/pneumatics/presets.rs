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
//! c.lines.iter_mut().for_each(|l| l.length.value = 15.0); // 15 m lines [m]
//! assert!(c.validate().is_ok());
//! ```

use super::circuit::{
    CircuitSpec, CylinderSpec, LineLump, LineModel, LineSpec, NodeSpec, ReservoirSpec, SensorKind,
    SensorSpec, StiffnessControllerSpec, ValveSpec,
};
use super::leakage::{CylinderLeakage, ValveImperfections};
use super::params::{fpmc2013, Param, Source};
use super::seal_friction::SealFriction;
use super::thermal::ChamberThermal;
use super::{Gas, HandParams, SpoolParams, ValveParams};

impl ValveParams {
    /// The `fpmc2013` valve orifice: sonic conductance, critical and laminar ratios.
    pub fn fpmc2013() -> Self {
        let d = fpmc2013();
        Self {
            sonic_conductance: d.sonic_conductance,
            critical_ratio: d.critical_ratio,
            laminar_ratio: d.laminar_ratio,
        }
    }
}

impl SpoolParams {
    /// The `fpmc2013` spool: `ω`, `ζ`, `K_v`, `u_max`.
    pub fn fpmc2013() -> Self {
        let d = fpmc2013();
        Self {
            natural_frequency: d.spool_natural_frequency,
            damping_ratio: d.spool_damping_ratio,
            gain: d.spool_gain,
            max_voltage: d.max_voltage,
        }
    }
}

impl HandParams {
    /// The `fpmc2013` hand: `m_h`, `B_h`, `k_h`.
    pub fn fpmc2013() -> Self {
        let d = fpmc2013();
        Self {
            mass: d.hand_mass,
            damping: d.hand_damping,
            stiffness: d.hand_stiffness,
        }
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
        let d = fpmc2013();
        Self {
            name: name.into(),
            joint: joint.into(),
            chamber1: chamber1.into(),
            chamber2: chamber2.into(),
            area: d.area,
            dead_volume: d.dead_volume,
            friction: d.friction,
            stroke: d.stroke,
            leakage: CylinderLeakage::none(),
            seal_friction: SealFriction::none(),
            thermal: ChamberThermal::Isothermal,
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
            length: d.line_length,
            diameter: d.line_diameter,
            lump: LineLump::To,
            segments: 1,
            model: LineModel::Lumped,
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
                    name: "supply".into(),
                    pressure: d.supply_pressure.clone(),
                },
                ReservoirSpec {
                    name: "exhaust".into(),
                    pressure: d.ambient_pressure.clone(),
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
                kp: d.kp.clone(),
                ks: d.ks.clone(),
                period: d.control_period.clone(),
                // Solved from valve 1's parameters (paper eq. 17) when the network compiles.
                p_eq: None,
                area: None,
                enabled: true,
            }],
            initial_pressure: None,
        }
    }
}

/// Rapier-style setters: `CylinderSpec::fpmc2013(..).area(3e-4).friction(1.0)`. Each sets the
/// value (SI, the unit of the field of the same name) and records [`Source::Code`].
macro_rules! param_setters {
    ($ty:ty { $($field:ident),* $(,)? }) => {
        impl $ty {
            $(
                #[doc = concat!(
                    "Sets `", stringify!($field), "` (SI, the unit documented on the field) and \
                     records it as set in code ([`Source::Code`])."
                )]
                #[must_use]
                pub fn $field(mut self, value: f64) -> Self {
                    self.$field = Param::new(value, Source::Code);
                    self
                }
            )*
        }
    };
}

param_setters!(CylinderSpec {
    area,
    dead_volume,
    friction,
    stroke
});
param_setters!(LineSpec { length, diameter });
param_setters!(ValveParams {
    sonic_conductance,
    critical_ratio,
    laminar_ratio
});
param_setters!(SpoolParams {
    natural_frequency,
    damping_ratio,
    gain,
    max_voltage
});
param_setters!(HandParams {
    mass,
    damping,
    stiffness
});
param_setters!(StiffnessControllerSpec { kp, ks, period });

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
