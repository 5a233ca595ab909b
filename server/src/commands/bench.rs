//! `wmr-server bench`.

use clap::Args;

/// Arguments of `bench`.
#[derive(Debug, Args)]
pub struct BenchArgs {}

/// Runs `bench`.
pub fn run(_a: &BenchArgs) -> anyhow::Result<()> {
    anyhow::bail!("not yet")
}
