//! Tasks bundled into the binary, so `plahx plan --example NAME` runs on a fresh machine.

/// A bundled PDDL task.
#[derive(Debug)]
pub struct Example {
    pub name: &'static str,
    pub about: &'static str,
    pub domain: &'static str,
    pub problem: &'static str,
}

pub const EXAMPLES: &[Example] = &[
    Example {
        name: "blocksworld",
        about: "PlanBench blocksworld instance 497 (5 blocks; MIT licence)",
        domain: include_str!("../examples/planbench-blocksworld/domain.pddl"),
        problem: include_str!("../examples/planbench-blocksworld/instance-497.pddl"),
    },
    Example {
        name: "gripper",
        about: "gripper with 10 balls, two rooms, two grippers (written for this project): \
                long enough that islands have work to share",
        domain: include_str!("../examples/gripper/domain.pddl"),
        problem: include_str!("../examples/gripper/gripper-10.pddl"),
    },
];

pub fn find(name: &str) -> Option<&'static Example> {
    EXAMPLES.iter().find(|e| e.name == name)
}
