//! Helper process of the e2e tests: connects to a server, opens a session of K envs, prints
//! `opened <session id>` and then idles until killed, so a test can kill -9 a real client.
//!
//! Usage: `e2e-client NAME K`.

use std::io::Write;
use std::time::Duration;
use wmr_server::client::Client;

fn main() -> anyhow::Result<()> {
    let args: Vec<String> = std::env::args().collect();
    anyhow::ensure!(args.len() == 3, "usage: e2e-client NAME K");
    let k: usize = args[2].parse()?;
    let mut c = Client::connect(&args[1], Duration::from_secs(10))?;
    let s = c.open(k, &wmr_server::task::TaskConfig::default())?;
    let mut obs = vec![0.0; k * s.obs_dim];
    c.reset(&s, None, &vec![1; k], &[], &mut obs)?;
    println!("opened {}", s.id);
    std::io::stdout().flush()?;
    loop {
        std::thread::sleep(Duration::from_secs(1));
    }
}
