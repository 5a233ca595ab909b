//! `wmr-server`: the command line (`cli`, one module per command in `commands`) over the pure
//! model of `wmr-envs`.

pub mod cli;
pub mod commands;
