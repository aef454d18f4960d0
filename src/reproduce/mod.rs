//! Reproducing the paper's section 3: the cases ([`cases`]), the runs at
//! each time-step level, and the verdicts ([`verdict`]). The command that
//! runs them is `rbcflow reproduce` (`cli::reproduce`).

pub mod cases;
pub mod outputs;
pub mod report;
pub mod verdict;
