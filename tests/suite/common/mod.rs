//! Helpers shared by test crates: the network's dual-number linearisation about a state, the
//! pressure transfer between two of its nodes read from it, and a one-cylinder circuit.

use nalgebra::{Complex, DMatrix, DVector};
use pneumatic_teleop::pneumatics::dual::Dual;
use pneumatic_teleop::pneumatics::Network;

/// Exact Jacobian of the network's right-hand side at the packed state `y0` (one dual
/// direction per state), no cylinders, valves at zero voltage.
#[allow(dead_code)]
pub fn jacobian(net: &Network, y0: &[f64]) -> DMatrix<f64> {
    let dim = y0.len();
    let volt = vec![Dual::new(0.0, 0.0); net.num_valves()];
    let mut jac = DMatrix::<f64>::zeros(dim, dim);
    let mut y: Vec<Dual> = y0.iter().map(|&v| Dual::new(v, 0.0)).collect();
    let mut dy = vec![Dual::new(0.0, 0.0); dim];
    for j in 0..dim {
        y[j].d = 1.0;
        net.rhs(&y, &volt, &[], &[], &mut dy);
        for i in 0..dim {
            jac[(i, j)] = dy[i].d;
        }
        y[j].d = 0.0;
    }
    jac
}

/// `P_out/P_in(s)` of the linearised network `jac`, with node 0's pressure the input (its mass
/// state held, driven as `V_in/(R·T)·P_in`) and node 1 the output: `C·(sI − A)⁻¹·B` on the
/// remaining states, by one LU solve. `rt` is `R·T` [J/kg].
#[allow(dead_code)]
pub fn node_pressure_transfer(
    net: &Network,
    jac: &DMatrix<f64>,
    rt: f64,
    s: Complex<f64>,
) -> Complex<f64> {
    let keep: Vec<usize> = (1..jac.nrows()).collect();
    let (v_in, v_out) = (net.node_volume(0, &[]), net.node_volume(1, &[]));
    let m = keep.len();
    let a = DMatrix::<Complex<f64>>::from_fn(m, m, |i, j| {
        let diag = if i == j { s } else { Complex::new(0.0, 0.0) };
        diag - Complex::new(jac[(keep[i], keep[j])], 0.0)
    });
    // ∂ṁ/∂m_in · dm_in/dP_in (= V_in/(RT)) for a unit inlet pressure.
    let b = DVector::<Complex<f64>>::from_fn(m, |i, _| {
        Complex::new(jac[(keep[i], 0)] * v_in / rt, 0.0)
    });
    let x = a.lu().solve(&b).expect("regular");
    x[0] * (rt / v_out)
}

/// One fpmc2013 cylinder `c` on nodes `a` (chamber 1) and `b`, both at `p0` \[Pa\], with the
/// given thermal model; with `valves`, each chamber fed by its own fpmc2013 valve (`va`, `vb`:
/// 7 bar supply, 1 atm exhaust), no controller.
#[allow(dead_code)]
pub fn one_cylinder(
    thermal: pneumatic_teleop::pneumatics::thermal::ChamberThermal,
    p0: f64,
    valves: bool,
) -> pneumatic_teleop::pneumatics::CircuitSpec {
    use pneumatic_teleop::pneumatics::circuit::{NodeSpec, ReservoirSpec, ValveSpec};
    use pneumatic_teleop::pneumatics::params::{Param, Source};
    use pneumatic_teleop::pneumatics::{CircuitSpec, CylinderSpec};
    let node = |name: &str| NodeSpec {
        name: name.into(),
        extra_volume: Param::new(0.0, Source::Code),
    };
    let mut cyl = CylinderSpec::fpmc2013("c", "j", "a", "b");
    cyl.thermal = thermal;
    let mut c = CircuitSpec {
        gas: Default::default(),
        reservoirs: vec![],
        nodes: vec![node("a"), node("b")],
        cylinders: vec![cyl],
        valves: vec![],
        lines: vec![],
        sensors: vec![],
        controllers: vec![],
        initial_pressure: Some(p0),
    };
    if valves {
        for (name, p) in [("supply", 701_325.0), ("exhaust", 101_325.0)] {
            c.reservoirs.push(ReservoirSpec {
                name: name.into(),
                pressure: Param::new(p, Source::Code),
            });
        }
        for (name, port) in [("va", "a"), ("vb", "b")] {
            c.valves
                .push(ValveSpec::fpmc2013(name, port, "supply", "exhaust"));
        }
    }
    c
}
