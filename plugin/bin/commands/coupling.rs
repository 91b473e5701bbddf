//! `coupling`: the coupling-accuracy table against the Rapier-free reference.

use crate::Res;

pub(crate) fn coupling() -> Res {
    use pneumatic_teleop::report::coupling::{
        iterations_markdown, markdown, measure, measure_iterations,
    };
    eprintln!("coupling: Rapier runs against the reference ...");
    let rows = measure()?;
    println!("{}", markdown(&rows));
    eprintln!("coupling: Rapier sub-steps per step (solver iterations) ...");
    println!("{}", iterations_markdown(&measure_iterations()?));
    Ok(())
}
