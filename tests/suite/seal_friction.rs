//! Seal friction as Rapier's implicit Coulomb element (`coupling::seal_friction`, issue 16) on a
//! lone rod: stiction without drift, break-away at the static force, sliding friction on the
//! Stribeck curve — at 1 ms and at Bevy's 1/60 s. Expected values are the friction law's
//! closed forms (`pneumatics::seal_friction`), never the element's own readings alone.

use pneumatic_teleop::coupling::{PrismaticJointHandle, SealFrictionJoint};
use pneumatic_teleop::pneumatics::seal_friction::SealFriction;
use rapier3d::prelude::*;

/// Rod mass [kg] (the rig's piston assembly).
const M: f64 = 0.2;

fn law(fc: f64, fb: f64, vs: f64) -> SealFriction {
    let mut f = SealFriction::none();
    f.coulomb.value = fc;
    f.breakaway.value = fb;
    f.stribeck_velocity.value = vs;
    f
}

/// A fixed barrel and a free rod on a prismatic joint along x, with a viscous damper `beta`
/// [N·s/m] (the joint's motor, implicit) and the seal friction element.
struct Bench {
    bodies: RigidBodySet,
    colliders: ColliderSet,
    impulse_joints: ImpulseJointSet,
    multibody_joints: MultibodyJointSet,
    pipeline: PhysicsPipeline,
    islands: IslandManager,
    broad_phase: DefaultBroadPhase,
    narrow_phase: NarrowPhase,
    ccd: CCDSolver,
    params: IntegrationParameters,
    rod: RigidBodyHandle,
    friction: SealFrictionJoint,
}

impl Bench {
    fn new(f: SealFriction, beta: f64, dt: f64) -> Self {
        let mut bodies = RigidBodySet::new();
        let mut impulse_joints = ImpulseJointSet::new();
        let multibody_joints = MultibodyJointSet::new();
        let barrel = bodies.insert(RigidBodyBuilder::fixed());
        let rod = bodies.insert(
            RigidBodyBuilder::dynamic()
                .additional_mass(M as Real)
                .can_sleep(false),
        );
        let mut joint = PrismaticJointBuilder::new(Vector::X).limits([-100.0, 100.0]);
        if beta > 0.0 {
            // (A motor with zero gains would be a rigid velocity lock in this Rapier.)
            joint = joint
                .motor_model(MotorModel::ForceBased)
                .motor_velocity(0.0, beta as Real);
        }
        let joint = joint.build();
        let jh = impulse_joints.insert(barrel, rod, joint, true);
        let friction = SealFrictionJoint::insert(
            PrismaticJointHandle::Impulse(jh),
            f,
            &mut impulse_joints,
            &multibody_joints,
        )
        .unwrap();
        let params = IntegrationParameters {
            dt: dt as Real,
            ..Default::default()
        };
        Self {
            bodies,
            colliders: ColliderSet::new(),
            impulse_joints,
            multibody_joints,
            pipeline: PhysicsPipeline::new(),
            islands: IslandManager::new(),
            broad_phase: DefaultBroadPhase::new(),
            narrow_phase: NarrowPhase::new(),
            ccd: CCDSolver::new(),
            params,
            rod,
            friction,
        }
    }

    fn x(&self) -> f64 {
        self.bodies[self.rod].translation().x as f64
    }

    fn v(&self) -> f64 {
        self.bodies[self.rod].linvel().x as f64
    }

    /// One step with the external force `f` [N] along +x on the rod.
    fn step(&mut self, f: f64) {
        let v = self.v();
        self.friction.pre_step(&mut self.impulse_joints, v);
        let rb = &mut self.bodies[self.rod];
        rb.reset_forces(true);
        rb.add_force(Vector::new(f as Real, 0.0, 0.0), true);
        self.pipeline.step(
            Vector::ZERO,
            &self.params,
            &mut self.islands,
            &mut self.broad_phase,
            &mut self.narrow_phase,
            &mut self.bodies,
            &mut self.colliders,
            &mut self.impulse_joints,
            &mut self.multibody_joints,
            &mut self.ccd,
            &(),
            &(),
        );
    }
}

const STEPS: [f64; 2] = [1e-3, 1.0 / 60.0];

#[test]
fn stiction_holds_below_breakaway_without_drift_for_10_s() {
    for dt in STEPS {
        for frac in [0.5, 0.95, 0.99] {
            let f = law(1.7, 2.5, 0.01);
            let mut b = Bench::new(f, 0.33, dt);
            let x0 = b.x();
            let n = (10.0 / dt).round() as usize;
            for _ in 0..n {
                b.step(frac * 2.5);
            }
            // Rigid velocity lock (damping 1e9 N·s/m): a creep of F/D ≈ 2.5e-9 m/s is 2.5e-8 m
            // over 10 s; the bound also covers f32 rounding of the position (≈ 1e-8 m).
            let drift = (b.x() - x0).abs();
            assert!(
                drift < 1e-6,
                "dt {dt}: {frac}·F_b moved the rod by {drift:e} m"
            );
        }
    }
}

#[test]
fn the_rod_breaks_away_at_the_static_force() {
    // A slow force ramp r = 1 N/s from 0: the rod stays until F = F_b, then the net force
    // F − F_s(v) > 0 accelerates it. Detected at 10 µm of travel: x = r·Δt³/(6m) after the
    // crossing, Δt ≈ 0.023 s, an overshoot of r·Δt ≈ 0.9 % of F_b = 2.5 N (below the 2 % asked).
    for dt in [1e-3, 1e-4] {
        let mut b = Bench::new(law(1.7, 2.5, 0.01), 0.0, dt);
        let x0 = b.x();
        let mut t = 0.0;
        let f_break = loop {
            let f = 1.0 * t;
            b.step(f);
            t += dt;
            if (b.x() - x0).abs() > 1e-5 {
                break f;
            }
            assert!(t < 5.0, "never broke away");
        };
        assert!(
            (f_break - 2.5).abs() <= 0.02 * 2.5,
            "dt {dt}: broke away at {f_break} N, F_b = 2.5 N"
        );
    }
}

#[test]
fn sliding_friction_follows_the_stribeck_curve() {
    // Constant force F above break-away with a viscous damper β large enough that the steady
    // state is stable on the curve's falling part (β > max|F_s'| ≈ 0.86·(F_b − F_c)/v_s = 69 N·s/m):
    // at the terminal velocity v*, F = F_s(v*) + β·v*, so the friction the rod felt there is
    // F − β·v*. Compared with the law's F_s(v*) at the measured v* — the same curve evaluated
    // where the rod actually slides, independently of the constraint's impulse — and the
    // impulse reading with it.
    let f = law(1.7, 2.5, 0.01);
    let beta = 100.0;
    for dt in STEPS {
        for force in [2.6, 3.0, 4.0, 6.0] {
            let mut b = Bench::new(f.clone(), beta, dt);
            // m/β = 2 ms: 2 s is ≥ 120 steps of settling even at 1/60 s.
            let n = (2.0 / dt).round() as usize;
            for _ in 0..n {
                b.step(force);
            }
            let v = b.v();
            assert!(v > 0.0, "dt {dt}, F {force}: not sliding");
            let felt = force - beta * v;
            let curve = f.magnitude(v);
            // 2 %: the bound. At the steady state the bound's one-step lag vanishes;
            // what remains is f32 rounding of the velocity (≈ 1e-9 relative).
            assert!(
                (felt - curve).abs() <= 0.02 * curve,
                "dt {dt}, F {force}: v* = {v} m/s, friction {felt} N, Stribeck {curve} N"
            );
            let h = dt / b.params.num_solver_iterations as f64;
            let read = -b.friction.force(&b.impulse_joints, h); // on the rod: against +x
            assert!(
                (read - curve).abs() <= 0.02 * curve,
                "dt {dt}, F {force}: impulse reading {read} N, Stribeck {curve} N"
            );
        }
    }
}
