//! Thin entry point: all logic lives in `rbcflow::cli`.

fn main() {
    std::process::exit(rbcflow::cli::main_with_args(std::env::args().collect()));
}
