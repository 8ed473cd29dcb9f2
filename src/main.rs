//! `stepstack`: the paper's reaching experiment, standing, pushes, push maps
//! and soaks, headless (the command line lives in `stepstack::app::cli`).

fn main() -> std::process::ExitCode {
    stepstack::app::cli::main()
}
