//! The `grist` command: `grist run SCENARIO.ron`, `grist check SCENARIO.ron`.

fn main() -> std::process::ExitCode {
    grist::cli::main(&grist::scenario::Kinds::bundled())
}
