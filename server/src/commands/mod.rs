//! One module per subcommand.

pub mod baseline;
pub mod bench;
pub mod serve;
