//! The whole `onsager` command line (`models`, `derive`, `eval`, `interfaces`,
//! `run`, `analyze`, `check`, …) for this crate's models:
//! `cargo run -p onsager-user-models -- run flory-huggins --out out`.

fn main() -> std::process::ExitCode {
    onsager::cli::main_with(&onsager_user_models::models())
}
