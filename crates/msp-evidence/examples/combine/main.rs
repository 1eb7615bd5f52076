//! Combines mass functions read as JSON Lines on stdin, one case a line.
//!
//! ```text
//! echo '{"frame": ["a","b"], "sources": [[{"set": ["a"], "mass": 0.6}, {"set": ["a","b"], "mass": 0.4}], [{"set": ["b"], "mass": 0.5}, {"set": ["a","b"], "mass": 0.5}]]}' \
//!   | cargo run -p msp-evidence --example combine
//! ```
//!
//! Each case gets one output line: the combination of all its sources under the case's
//! `"rule"` (`"dempster"` by default, `"conjunctive"`, `"disjunctive"`, `"yager"`,
//! `"dubois_prade"`, `"pcr6"`, `"cautious"`; the unnormalised conjunctive and cautious rules
//! list the empty set when they keep mass on it), the conflict (m(∅) of the sources'
//! unnormalised conjunctive combination), belief and plausibility of every focal set of the
//! (normalised) result and the pignistic probabilities; or `{"error": "..."}` (a malformed
//! line, invalid masses, a combination beyond the crate's limits, a line longer than 16 MiB),
//! and the run goes on with the next line.

mod case;

use std::io::{self, BufWriter};
use std::process::ExitCode;

fn main() -> ExitCode {
    let stdin = io::stdin().lock();
    let out = BufWriter::new(io::stdout().lock());
    match case::answer_all(stdin, out, case::MAX_LINE_BYTES) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("combine: {e}");
            ExitCode::FAILURE
        }
    }
}
