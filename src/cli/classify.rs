//! `rbcflow classify RUN_DIR... [--json]`: the classified outcome of runs.

use super::CliError;
use crate::io::run_data::classify_run;
use anyhow::Result;
use serde::Serialize;
use std::path::PathBuf;

/// One body's line of the output.
#[derive(Serialize)]
struct Row<'a> {
    run: String,
    case: &'a str,
    #[serde(flatten)]
    classification: &'a crate::diagnostics::classify::Classification,
}

/// Classify each folder; a folder that cannot be read is bad input (exit 2)
/// after the others are printed.
pub(super) fn classify_cmd(dirs: &[PathBuf], json: bool) -> Result<i32> {
    let mut rows_json = Vec::new();
    let mut failed = Vec::new();
    for d in dirs {
        match classify_run(d) {
            Ok((run, list)) => {
                for c in &list {
                    if json {
                        rows_json.push(serde_json::to_value(Row {
                            run: d.display().to_string(),
                            case: &run.case,
                            classification: c,
                        })?);
                    } else {
                        outln!(
                            "{}  {}  {}{}  {}",
                            d.display(),
                            c.body,
                            c.outcome.label(),
                            if c.settled { " (settled)" } else { "" },
                            c.description
                        );
                    }
                }
            }
            Err(e) => failed.push(e.to_string()),
        }
    }
    if json {
        outln!("{}", serde_json::to_string_pretty(&rows_json)?);
    }
    if failed.is_empty() {
        Ok(0)
    } else {
        Err(CliError::Input(failed.join("; ")).into())
    }
}
