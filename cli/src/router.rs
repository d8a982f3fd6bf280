//! `spherebot router`: a Zenoh router (the zenoh crate's own router mode)
//! between plant hosts and controller hosts; and `spherebot list`: the robots
//! alive on the bus, from their plants' liveliness tokens, across hosts.

use std::collections::BTreeMap;
use std::path::PathBuf;
use std::sync::atomic::Ordering;
use std::sync::Arc;
use std::time::Duration;

use clap::Args;
use spherebot_bus::zenoh_bus::{self, alive_robots, AliveRobot, ZenohController};
use spherebot_bus::{ZenohMode, ZenohOptions};
use zenoh::Wait;

use crate::serve::ZenohModeName;

/// Options of `spherebot router`.
#[derive(Args)]
pub struct RouterArgs {
    /// Listen on this endpoint (repeat for several; default `tcp/[::]:7447`, every interface).
    #[arg(long = "listen", value_name = "ENDPOINT")]
    pub listen: Vec<String>,
    /// Connect to this endpoint: another router (repeat for several).
    #[arg(long = "connect", value_name = "ENDPOINT")]
    pub connect: Vec<String>,
    /// Find and announce peers by UDP multicast (224.0.0.224:7446); off by default.
    #[arg(long)]
    pub multicast_scouting: bool,
    /// Do not answer admin-space queries (`@/<zid>/router`: sessions and links, read only;
    /// `spherebot list` shows the plants' addresses from it).
    #[arg(long)]
    pub no_admin_space: bool,
    /// Link lease the router announces, ms: its sessions drop a silent router after this long
    /// (Zenoh's default 10000). The router drops a silent session (power loss, cable pull)
    /// after that session's own lease (10 s for plants and controllers).
    #[arg(long, value_name = "MS")]
    pub lease_ms: Option<u64>,
    /// A Zenoh json5 config file as the base; `mode` is set to router and the options given here override it.
    #[arg(long)]
    pub zenoh_config: Option<PathBuf>,
    /// No log lines on stderr.
    #[arg(long, short)]
    pub quiet: bool,
}

fn cfg_err(key: &str) -> impl FnOnce(zenoh::Error) -> crate::CliError + '_ {
    move |e| crate::CliError::caused(format!("router config `{key}`"), e)
}

/// The router's Zenoh config.
fn router_config(a: &RouterArgs) -> Result<zenoh::Config, crate::CliError> {
    let mut c = match &a.zenoh_config {
        Some(f) => zenoh::Config::from_file(f)
            .map_err(|e| crate::CliError::caused(format!("reading the Zenoh config {}", f.display()), e))?,
        None => zenoh::Config::default(),
    };
    let json = |v: &[String]| format!("[{}]", v.iter().map(|e| format!("{e:?}")).collect::<Vec<_>>().join(","));
    let mut set = |k: &'static str, v: String| c.insert_json5(k, &v).map_err(cfg_err(k));
    set("mode", "\"router\"".into())?;
    let file = a.zenoh_config.is_some();
    if !a.listen.is_empty() {
        set("listen/endpoints", json(&a.listen))?;
    } else if !file {
        set("listen/endpoints", "[\"tcp/[::]:7447\"]".into())?;
    }
    if !a.connect.is_empty() {
        set("connect/endpoints", json(&a.connect))?;
        // Keep trying a router that is not up yet, or restarted (1 s, backing off to 4 s).
        set("connect/timeout_ms", "-1".into())?;
        set("connect/exit_on_failure", "false".into())?;
    }
    if !file {
        // A fleet reply goes through the router whole, as through the plant's and controller's sessions.
        set(zenoh_bus::TX_DATA_QUEUE_KEY, zenoh_bus::TX_DATA_BATCHES.to_string())?;
    }
    if a.multicast_scouting || !file {
        set("scouting/multicast/enabled", a.multicast_scouting.to_string())?;
    }
    if !a.no_admin_space || !file {
        set("adminspace/enabled", (!a.no_admin_space).to_string())?;
        set("adminspace/permissions/read", "true".into())?;
        set("adminspace/permissions/write", "false".into())?;
    }
    if let Some(ms) = a.lease_ms {
        if ms == 0 {
            return Err("--lease-ms must be at least 1".into());
        }
        set("transport/link/tx/lease", ms.to_string())?;
    }
    Ok(c)
}

/// Run `spherebot router` until SIGINT/SIGTERM.
pub fn run_router(a: RouterArgs) -> crate::CliResult {
    for e in a.listen.iter().chain(&a.connect) {
        if !e.contains('/') {
            return Err(format!("endpoint `{e}` is not PROTOCOL/ADDRESS (e.g. tcp/10.0.0.1:7447)").into());
        }
    }
    let config = router_config(&a)?;
    let stop = Arc::new(std::sync::atomic::AtomicBool::new(false));
    for sig in [signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM] {
        signal_hook::flag::register_conditional_shutdown(sig, 1, stop.clone())
            .map_err(|e| crate::CliError::caused("installing the SIGINT/SIGTERM handler failed", e))?;
        signal_hook::flag::register(sig, stop.clone())
            .map_err(|e| crate::CliError::caused("installing the SIGINT/SIGTERM handler failed", e))?;
    }
    let listen = config.get_json("listen/endpoints").unwrap_or_default();
    let listen = serde_json::from_str::<Vec<String>>(&listen).map(|v| v.join(" ")).unwrap_or(listen);
    let session = zenoh::open(config)
        .wait()
        .map_err(|e| crate::CliError::caused("starting the Zenoh router failed (is the port taken?)", e))?;
    {
        use std::io::Write;
        let mut out = std::io::stdout().lock();
        let _ = writeln!(out, "router {} listening on {listen}", session.zid());
        let _ = out.flush();
    }
    if !a.quiet && !a.connect.is_empty() {
        eprintln!("router {}: connecting to {}", session.zid(), a.connect.join(", "));
    }
    while !stop.load(Ordering::SeqCst) {
        std::thread::sleep(Duration::from_millis(50));
    }
    let zid = session.zid();
    session.close().wait().map_err(|e| crate::CliError::caused("closing the Zenoh router failed", e))?;
    if !a.quiet {
        eprintln!("router {zid} stopped");
    }
    Ok(())
}

/// Options of `spherebot list`.
#[derive(Args)]
pub struct ListArgs {
    /// Zenoh endpoint to connect to: a router (or a plant peer's listen endpoint).
    #[arg(long, default_value = "tcp/127.0.0.1:7447")]
    pub endpoint: String,
    /// Zenoh mode of this session.
    #[arg(long, value_enum, default_value = "client")]
    pub zenoh_mode: ZenohModeName,
    /// A Zenoh json5 config file, used as it is instead of --endpoint/--zenoh-mode.
    #[arg(long)]
    pub zenoh_config: Option<PathBuf>,
    /// Only robots whose name matches this key-expression chunk (`*`, `fleet-*`).
    #[arg(long, default_value = "*")]
    pub robot: String,
    /// How long to collect answers (and to wait for the endpoint), s.
    #[arg(long, default_value_t = 3.0)]
    pub timeout: f64,
}

/// What a router's admin space says of one session: its kind and remote address.
#[derive(Debug, Clone)]
struct SessionSeen {
    whatami: String,
    address: String,
}

/// Sessions known to the routers `session` reaches (admin space `@/*/router`), by zid.
fn routers_sessions(session: &zenoh::Session, timeout: Duration) -> BTreeMap<String, SessionSeen> {
    let mut seen = BTreeMap::new();
    let Ok(replies) = session.get("@/*/router").timeout(timeout).wait() else { return seen };
    let deadline = std::time::Instant::now() + timeout;
    while let Ok(Some(reply)) = replies.recv_timeout(deadline.saturating_duration_since(std::time::Instant::now())) {
        let Ok(sample) = reply.result() else { continue };
        let Ok(v) = serde_json::from_slice::<serde_json::Value>(&sample.payload().to_bytes()) else { continue };
        for s in v["sessions"].as_array().into_iter().flatten() {
            let (Some(zid), Some(whatami)) = (s["peer"].as_str(), s["whatami"].as_str()) else { continue };
            // The link's far end, as the router sees it: the session's address.
            let address = s["links"][0]["dst"].as_str().unwrap_or("").to_string();
            seen.insert(zid.to_string(), SessionSeen { whatami: whatami.to_string(), address });
        }
    }
    seen
}

/// Run `spherebot list`: a table of the robots alive on the bus.
pub fn run_list(a: ListArgs) -> crate::CliResult {
    if !(a.timeout.is_finite() && a.timeout > 0.0) {
        return Err("--timeout must be finite and > 0".into());
    }
    if a.robot.is_empty() || a.robot.contains('/') {
        return Err(format!("--robot must be one key-expression chunk (no `/`), got `{}`", a.robot).into());
    }
    let timeout = Duration::from_secs_f64(a.timeout);
    let opts = ZenohOptions {
        endpoint: a.endpoint.clone(),
        mode: match a.zenoh_mode {
            ZenohModeName::Peer => ZenohMode::Peer,
            ZenohModeName::Client => ZenohMode::Client,
        },
        config_file: a.zenoh_config.clone(),
    };
    let session = ZenohController::open(&opts, timeout)
        .map_err(|e| crate::CliError::caused(format!("connecting to {} failed", a.endpoint), e))?;
    let robots = alive_robots(&session, &a.robot, timeout)
        .map_err(|e| crate::CliError::caused("listing the robots failed", e))?;
    let seen = routers_sessions(&session, timeout);
    let _ = session.close().wait();
    print!("{}", table(&robots, &seen));
    Ok(())
}

/// The table `spherebot list` prints: one robot per line, then a summary.
fn table(robots: &[AliveRobot], seen: &BTreeMap<String, SessionSeen>) -> String {
    let rows: Vec<[String; 4]> = robots
        .iter()
        .map(|r| {
            let zid = r.zid.clone().unwrap_or_else(|| "-".into());
            let transport = match r.zid.as_ref().and_then(|z| seen.get(z)) {
                Some(s) if !s.address.is_empty() => format!("zenoh {} {}", s.whatami, s.address),
                Some(s) => format!("zenoh {}", s.whatami),
                None => "zenoh".into(),
            };
            [r.robot.clone(), r.host.clone().unwrap_or_else(|| "-".into()), zid, transport]
        })
        .collect();
    let head = ["ROBOT", "HOST", "PLANT ZID", "TRANSPORT (as the router sees it)"];
    let mut w = head.map(str::len);
    for row in &rows {
        for (i, c) in row.iter().enumerate() {
            w[i] = w[i].max(c.len());
        }
    }
    let line =
        |c: [&str; 4]| format!("{:<a$}  {:<b$}  {:<c$}  {}\n", c[0], c[1], c[2], c[3], a = w[0], b = w[1], c = w[2]);
    let mut out = line(head);
    for r in &rows {
        out += &line([&r[0], &r[1], &r[2], &r[3]]);
    }
    let sessions: std::collections::BTreeSet<&str> = robots.iter().filter_map(|r| r.zid.as_deref()).collect();
    let hosts: std::collections::BTreeSet<&str> = robots.iter().filter_map(|r| r.host.as_deref()).collect();
    out += &format!(
        "{} robot{} alive, {} plant session{}, {} host{}\n",
        robots.len(),
        if robots.len() == 1 { "" } else { "s" },
        sessions.len(),
        if sessions.len() == 1 { "" } else { "s" },
        hosts.len(),
        if hosts.len() == 1 { "" } else { "s" }
    );
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_table_has_one_line_per_robot_and_a_summary() {
        let robots = vec![
            AliveRobot { robot: "a-0".into(), zid: Some("1f".into()), host: Some("plant-a".into()) },
            AliveRobot { robot: "b-0".into(), zid: Some("2e".into()), host: Some("plant-b".into()) },
            AliveRobot { robot: "old".into(), zid: None, host: None },
        ];
        let mut seen = BTreeMap::new();
        seen.insert("1f".to_string(), SessionSeen { whatami: "client".into(), address: "tcp/10.0.1.2:4000".into() });
        let t = table(&robots, &seen);
        let lines: Vec<&str> = t.lines().collect();
        assert_eq!(lines.len(), 5, "{t}");
        assert!(lines[0].starts_with("ROBOT"));
        let cols: Vec<&str> = lines[1].split_whitespace().collect();
        assert_eq!(cols, ["a-0", "plant-a", "1f", "zenoh", "client", "tcp/10.0.1.2:4000"]);
        let cols: Vec<&str> = lines[2].split_whitespace().collect();
        assert_eq!(cols, ["b-0", "plant-b", "2e", "zenoh"]);
        let cols: Vec<&str> = lines[3].split_whitespace().collect();
        assert_eq!(cols, ["old", "-", "-", "zenoh"]);
        assert_eq!(lines[4], "3 robots alive, 2 plant sessions, 2 hosts");
    }

    #[test]
    fn router_options_reach_the_config() {
        let a = RouterArgs {
            listen: vec!["tcp/10.0.0.1:7447".into(), "tcp/10.0.1.1:7447".into()],
            connect: vec![],
            multicast_scouting: false,
            no_admin_space: false,
            lease_ms: Some(2000),
            zenoh_config: None,
            quiet: true,
        };
        let c = router_config(&a).expect("config");
        assert_eq!(c.get_json("mode").expect("mode"), "\"router\"");
        assert_eq!(c.get_json("listen/endpoints").expect("listen"), r#"["tcp/10.0.0.1:7447","tcp/10.0.1.1:7447"]"#);
        assert_eq!(c.get_json("scouting/multicast/enabled").expect("scouting"), "false");
        assert_eq!(c.get_json("adminspace/enabled").expect("admin"), "true");
        assert_eq!(c.get_json("transport/link/tx/lease").expect("lease"), "2000");
        assert_eq!(c.get_json(zenoh_bus::TX_DATA_QUEUE_KEY).expect("queue"), zenoh_bus::TX_DATA_BATCHES.to_string());
        let bad = RouterArgs { lease_ms: Some(0), ..a };
        assert!(router_config(&bad).is_err());
    }
}
