//! `wmr-envs`: the pure model of wmr-gym, with no I/O.
//!
//! It implements Becerra, Colunga and Romero, *Robust trajectory tracking controllers for
//! pose-regulation of wheeled mobile robots*: the perturbed unicycle (1), the virtual control
//! point (2)-(4), the PI controller (6) and the super-twisting controller (13), the parabolic
//! references (22)/(24) chosen by a generalised Algorithm 1, plus a `centre` reference mode,
//! disturbance models, closed-loop runs with their metrics, and the paper's scenarios.

pub mod angle;
pub mod controller;
pub mod disturbance;
pub mod episode;
pub mod estimator;
pub mod limits;
pub mod metrics;
pub mod plant;
pub mod reference;
pub mod robot;
pub mod scenario;
mod serde_forms;
pub mod sim;
pub mod task;
