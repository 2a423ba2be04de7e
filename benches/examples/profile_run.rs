//! A release driver for instruction counts: `runs` five-second sine-tracking runs of one
//! controller on the default plant, nothing else. Under `valgrind --tool=callgrind` the counts
//! per sample are the loop's own, free of the benchmark harness and of the load on the machine:
//!
//! ```sh
//! cargo build --release -p gimbalctl-benches --example profile_run
//! valgrind --tool=callgrind target/release/examples/profile_run nnftsmc adaptive 2
//! ```
//!
//! Arguments: the controller (`pid`, `smc`, `ftsmc`, `gftsmc`, `nnftsmc`), the stepping
//! (`adaptive` or `fixed`, 10 sub-steps) and the number of runs.

use gimbalctl_benches::{Kind, RUN_SAMPLES, Steps, closed_loop, run};
use std::process::ExitCode;

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let kind = Kind::ALL
        .into_iter()
        .find(|k| Some(k.name()) == args.first().map(String::as_str));
    let steps = match args.get(1).map(String::as_str) {
        Some("adaptive") | None => Some(Steps::DEFAULT),
        Some("fixed") => Some(Steps::fixed(10)),
        Some(_) => None,
    };
    let runs = args.get(2).map_or(Ok(1), |r| r.parse::<usize>());
    let (Some(kind), Some(steps), Ok(runs)) = (kind, steps, runs) else {
        eprintln!("usage: profile_run <pid|smc|ftsmc|gftsmc|nnftsmc> [adaptive|fixed] [runs]");
        return ExitCode::from(2);
    };
    let mut closed = closed_loop::<f64>(kind, steps);
    let mut checksum = 0.0;
    for _ in 0..runs {
        closed.reset();
        checksum += run(&mut closed, RUN_SAMPLES).torque.sum();
    }
    // Printed so the optimiser keeps the runs.
    println!(
        "{} samples, last torques summed: {checksum:.6e}",
        runs * RUN_SAMPLES
    );
    ExitCode::SUCCESS
}
