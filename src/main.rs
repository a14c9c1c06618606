//! The `tracker` command line.

mod cli;
mod flags;

fn main() {
    std::process::exit(cli::run());
}
