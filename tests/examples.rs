//! Runs the examples the book includes, so that the book's code cannot rot: `custom_force`
//! checks its own result against the terminal velocity, `settle` must run to the end.

#[path = "../examples/custom_force.rs"]
mod custom_force;
#[path = "../examples/settle.rs"]
mod settle;

#[test]
fn custom_force_example_reaches_terminal_velocity() {
    custom_force::main().unwrap();
}

#[test]
fn settle_example_runs() {
    settle::main().unwrap();
}
