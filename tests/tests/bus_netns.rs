//! Several hosts through a Zenoh router, with Linux network namespaces as the
//! hosts: a router host, two plant hosts (`spherebot serve --robots 50`
//! each, Zenoh client mode to the router), a fleet host (`serve --fleet`, one
//! fleet of 20 robots) and a controller host (`netns_driver`: 100 robot
//! controllers and the fleet's in one process, each driving step after step,
//! compared bit for bit with the library). Each host has its own subnet with
//! the router host (a veth pair), and nothing else: the router routes
//! between them. Addresses exist only inside the namespaces made here (named
//! `sbnet-<pid>-…`, so runs never collide); everything is torn down by a
//! guard, also on failure, and by the watchdog before it aborts; a later run
//! removes namespaces left by a run that was killed.
//!
//! Faults across hosts, one after the other, mid-drive (docs/fleets.md has
//! the table): the router is SIGKILLed and started again (the drive goes
//! on, no plant or controller restarted); host B's link is down for longer
//! than the lease (its sessions drop and reconnect, the same plant process
//! answers the re-sent commands, nothing lost or stepped twice); hosts A and
//! F are lost (links cut, processes SIGKILLed: every robot, each of the
//! fleet's by name, reported within the lease + 2 s, its rows kept); host A
//! is restarted (`PlantRestarted`, reset, drive on). At the end every row of
//! every run is recomputed with the library, plant B's step counts are its
//! controllers' rows, and the router stops cleanly on SIGTERM. The measured
//! times are printed (`--nocapture`).
//!
//! Needs root (CI runs as root). Skips, saying so, only where `ip netns add`
//! itself fails.

use spherebot_tests::netns::{library_rows, LEASE};
use spherebot_tests::spherebot_bin as bin;
use std::io::{BufRead, BufReader, Write};
use std::process::{Child, ChildStdin, Command, Stdio};
use std::sync::mpsc::channel;
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

const ROBOTS: usize = 50;
const FLEET_ROBOTS: usize = 20;
/// Each controller's pause between steps, ms.
const PAUSE_MS: u64 = 20;
/// The router's link lease (`--lease-ms`): plants and controllers drop a silent router after this long.
const ROUTER_LEASE_MS: &str = "4000";
/// The processes started here end by themselves after this long, whatever happens to the test.
const LIFETIME: &str = "300";

fn ip(args: &[&str]) -> Result<(), String> {
    let out = Command::new("ip").args(args).output().map_err(|e| format!("ip {}: {e}", args.join(" ")))?;
    if out.status.success() {
        Ok(())
    } else {
        Err(format!("ip {}: {}", args.join(" "), String::from_utf8_lossy(&out.stderr).trim()))
    }
}

fn ip_ok(args: &[&str]) {
    ip(args).unwrap_or_else(|e| panic!("{e}"));
}

/// The processes in namespace `ns`.
fn ns_pids(ns: &str) -> Vec<String> {
    Command::new("ip")
        .args(["netns", "pids", ns])
        .output()
        .map(|o| String::from_utf8_lossy(&o.stdout).split_whitespace().map(String::from).collect())
        .unwrap_or_default()
}

/// SIGKILL every process in `ns` and wait (bounded) until none is left.
fn kill_ns(ns: &str) {
    let t0 = Instant::now();
    loop {
        let pids = ns_pids(ns);
        if pids.is_empty() || t0.elapsed() > Duration::from_secs(10) {
            return;
        }
        let _ = Command::new("kill").arg("-KILL").args(&pids).stderr(Stdio::null()).status();
        std::thread::sleep(Duration::from_millis(50));
    }
}

/// Kill what runs in the namespaces and delete them.
fn teardown(names: &[String]) {
    for ns in names {
        kill_ns(ns);
        let _ = ip(&["netns", "del", ns]);
    }
}

/// Namespaces of earlier runs whose test process is gone (killed before its guard ran).
fn sweep_stale() {
    let Ok(out) = Command::new("ip").args(["netns", "list"]).output() else { return };
    let stale: Vec<String> = String::from_utf8_lossy(&out.stdout)
        .lines()
        .filter_map(|l| l.split_whitespace().next())
        .filter(|n| {
            n.strip_prefix("sbnet-")
                .and_then(|r| r.split('-').next())
                .is_some_and(|pid| !std::path::Path::new(&format!("/proc/{pid}")).exists())
        })
        .map(String::from)
        .collect();
    if !stale.is_empty() {
        eprintln!("netns: removing namespaces of earlier, killed runs: {stale:?}");
        teardown(&stale);
    }
}

/// The test's hosts: deleted (with everything running in them) on drop.
struct Hosts {
    names: Vec<String>,
    children: Vec<Child>,
}

impl Drop for Hosts {
    fn drop(&mut self) {
        teardown(&self.names);
        for c in &mut self.children {
            let _ = c.kill();
            let _ = c.wait();
        }
    }
}

/// Abort the test binary after `secs`, tearing the namespaces down first (drop the sender to disarm).
fn watchdog(secs: u64, names: Vec<String>) -> std::sync::mpsc::Sender<()> {
    let (tx, rx) = channel::<()>();
    std::thread::spawn(move || {
        if let Err(std::sync::mpsc::RecvTimeoutError::Timeout) = rx.recv_timeout(Duration::from_secs(secs)) {
            eprintln!("watchdog: the netns test is still running after {secs} s: tearing down and aborting");
            teardown(&names);
            std::process::abort();
        }
    });
    tx
}

/// A process started in a namespace: its stdout lines, each with the
/// instant it came, its stderr collected.
struct Proc {
    lines: Arc<Mutex<Vec<(Instant, String)>>>,
    /// Lines before this one have been looked at by `expect_line`.
    cursor: usize,
    stderr: Arc<Mutex<String>>,
    stdin: Option<ChildStdin>,
    /// Its index in `Hosts::children`.
    child: usize,
    what: String,
}

impl Proc {
    fn log(&self) -> String {
        self.stderr.lock().expect("lock").clone()
    }

    /// Stdout lines so far.
    fn len(&self) -> usize {
        self.lines.lock().expect("lock").len()
    }

    /// The next stdout line starting with `prefix` (after the last one
    /// returned), within `secs`, with the instant it came.
    fn expect_at(&mut self, prefix: &str, secs: u64) -> (Instant, String) {
        let deadline = Instant::now() + Duration::from_secs(secs);
        loop {
            {
                let lines = self.lines.lock().expect("lock");
                if let Some(k) = lines[self.cursor..].iter().position(|(_, l)| l.starts_with(prefix)) {
                    self.cursor += k + 1;
                    return lines[self.cursor - 1].clone();
                }
            }
            if Instant::now() > deadline {
                panic!("{}: no line `{prefix}…` within {secs} s; stderr:\n{}", self.what, self.log());
            }
            std::thread::sleep(Duration::from_millis(5));
        }
    }

    fn expect_line(&mut self, prefix: &str, secs: u64) -> String {
        self.expect_at(prefix, secs).1
    }

    /// The stdout lines from line `from` on that `want`, once there are
    /// `count` of them (within `secs`).
    fn collect(&self, from: usize, want: impl Fn(&str) -> bool, count: usize, secs: u64) -> Vec<(Instant, String)> {
        let deadline = Instant::now() + Duration::from_secs(secs);
        loop {
            let got: Vec<(Instant, String)> =
                self.lines.lock().expect("lock")[from..].iter().filter(|(_, l)| want(l)).cloned().collect();
            if got.len() >= count {
                return got;
            }
            if Instant::now() > deadline {
                panic!(
                    "{}: {} of {count} lines within {secs} s: {got:?}; stderr:\n{}",
                    self.what,
                    got.len(),
                    self.log()
                );
            }
            std::thread::sleep(Duration::from_millis(5));
        }
    }

    fn say(&mut self, line: &str) {
        let w = self.stdin.as_mut().expect("stdin");
        writeln!(w, "{line}").and_then(|()| w.flush()).expect("write to the driver");
    }
}

/// Start `args` in namespace `ns` (as `ip netns exec NS timeout -s KILL LIFETIME ARGS…`).
fn spawn_in(hosts: &mut Hosts, ns: &str, hostname: Option<&str>, args: &[String], what: &str) -> Proc {
    let mut cmd = Command::new("ip");
    cmd.args(["netns", "exec", ns]);
    if let Some(h) = hostname {
        // Its own UTS namespace too, so the host name is the host's own.
        cmd.args(["unshare", "--uts", "sh", "-c", "hostname \"$1\" && shift && exec \"$@\"", "sh", h]);
    }
    cmd.args(["timeout", "-s", "KILL", LIFETIME]).args(args);
    let mut child = cmd
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap_or_else(|e| panic!("spawn {what}: {e}"));
    let stderr = Arc::new(Mutex::new(String::new()));
    let (err, s2) = (child.stderr.take().expect("stderr"), stderr.clone());
    std::thread::spawn(move || {
        for line in BufReader::new(err).lines().map_while(Result::ok) {
            let mut s = s2.lock().expect("lock");
            s.push_str(&line);
            s.push('\n');
        }
    });
    let lines = Arc::new(Mutex::new(Vec::new()));
    let (out, l2) = (child.stdout.take().expect("stdout"), lines.clone());
    std::thread::spawn(move || {
        for line in BufReader::new(out).lines().map_while(Result::ok) {
            l2.lock().expect("lock").push((Instant::now(), line));
        }
    });
    let stdin = child.stdin.take();
    hosts.children.push(child);
    Proc { lines, cursor: 0, stderr, stdin, child: hosts.children.len() - 1, what: what.to_string() }
}

/// `spherebot serve` on a plant host (`extra`: `--robots 50`, `--fleet`), once its `serving` lines are in.
fn serve_host(hosts: &mut Hosts, ns: &str, hostname: &str, router: &str, prefix: &str, extra: &[&str]) -> Proc {
    let args: Vec<String> = [bin().to_str().expect("path"), "serve", "--transport", "zenoh", "--zenoh-mode", "client"]
        .iter()
        .map(|s| s.to_string())
        .chain(["--endpoint".into(), router.into(), "--robot".into(), prefix.into(), "-q".into()])
        .chain(extra.iter().map(|s| s.to_string()))
        .collect();
    let mut p = spawn_in(hosts, ns, Some(hostname), &args, &format!("plant host {hostname}"));
    let serving = if extra.contains(&"--fleet") { 1 } else { ROBOTS };
    for _ in 0..serving {
        p.expect_line("serving ", 30);
    }
    p
}

/// The `spherebot` process in namespace `ns` (not its `timeout` parent).
fn spherebot_pid(ns: &str) -> String {
    ns_pids(ns)
        .into_iter()
        .find(|p| std::fs::read_to_string(format!("/proc/{p}/comm")).is_ok_and(|c| c.trim() == "spherebot"))
        .unwrap_or_else(|| panic!("no spherebot process in {ns}"))
}

/// `spherebot router` on the router host, listening on each subnet, once up.
fn start_router(hosts: &mut Hosts, ns: &str) -> Proc {
    let mut args: Vec<String> =
        vec![bin().to_str().expect("path").into(), "router".into(), "--lease-ms".into(), ROUTER_LEASE_MS.into()];
    for k in 1..=4 {
        args.extend(["--listen".into(), format!("tcp/10.213.{k}.1:7447")]);
    }
    spawn_in(hosts, ns, None, &args, "router")
}

/// One row of `spherebot list`.
#[derive(Debug, Clone)]
struct Row {
    robot: String,
    host: String,
    zid: String,
    transport: String,
}

/// `spherebot list` on the controller host: its rows and its summary line.
fn list(ns: &str, router: &str) -> (Vec<Row>, String) {
    let out = Command::new("ip")
        .args(["netns", "exec", ns, "timeout", "-s", "KILL", "60"])
        .arg(bin())
        .args(["list", "--zenoh-mode", "client", "--endpoint", router, "--timeout", "3"])
        .output()
        .expect("spherebot list");
    let text = String::from_utf8_lossy(&out.stdout).to_string();
    assert!(out.status.success(), "spherebot list failed: {}\n{text}", String::from_utf8_lossy(&out.stderr));
    let lines: Vec<&str> = text.lines().collect();
    assert!(lines.len() >= 2 && lines[0].starts_with("ROBOT"), "list output:\n{text}");
    let rows = lines[1..lines.len() - 1]
        .iter()
        .map(|l| {
            let c: Vec<&str> = l.split_whitespace().collect();
            assert!(c.len() >= 4, "list row `{l}`");
            Row { robot: c[0].into(), host: c[1].into(), zid: c[2].into(), transport: c[3..].join(" ") }
        })
        .collect();
    (rows, lines[lines.len() - 1].to_string())
}

/// The rows of host `prefix`: exactly its robots, one plant session, on `hostname`, at `addr`. Returns the zid.
fn check_host(rows: &[Row], prefix: &str, hostname: &str, addr: &str) -> String {
    let mine: Vec<&Row> = rows.iter().filter(|r| r.robot.starts_with(&format!("{prefix}-"))).collect();
    let mut names: Vec<String> = mine.iter().map(|r| r.robot.clone()).collect();
    names.sort();
    let mut want: Vec<String> = (0..ROBOTS).map(|i| format!("{prefix}-{i}")).collect();
    want.sort();
    assert_eq!(names, want, "robots of host {hostname} in `spherebot list`");
    let zid = mine[0].zid.clone();
    for r in &mine {
        assert_eq!(r.host, hostname, "{r:?}");
        assert_eq!(r.zid, zid, "one plant session per host: {r:?}");
        assert!(r.transport.starts_with("zenoh client tcp/") && r.transport.contains(addr), "{r:?}");
    }
    zid
}

/// The driver's step counts now (host A's, B's, the fleet's).
fn progress(driver: &mut Proc) -> (Instant, [u64; 3]) {
    driver.say("progress");
    let (t, l) = driver.expect_at("progress ", 10);
    let v: Vec<u64> = l.split_whitespace().skip(1).map(|x| x.parse().expect("count")).collect();
    (t, [v[0], v[1], v[2]])
}

/// Seconds from `t0` to `t`.
fn secs(t0: Instant, t: Instant) -> f64 {
    t.saturating_duration_since(t0).as_secs_f64()
}

/// The earliest and latest of `times` after `t0`, s.
fn span(t0: Instant, times: &[(Instant, String)]) -> (f64, f64) {
    if times.is_empty() {
        return (f64::NAN, f64::NAN);
    }
    let s: Vec<f64> = times.iter().map(|(t, _)| secs(t0, *t)).collect();
    (s.iter().copied().fold(f64::INFINITY, f64::min), s.iter().copied().fold(0.0, f64::max))
}

/// The names `lines` (`WORD NAME …`) give, sorted.
fn names(lines: &[(Instant, String)], word: usize) -> Vec<String> {
    let mut v: Vec<String> =
        lines.iter().map(|(_, l)| l.split_whitespace().nth(word).expect("name").to_string()).collect();
    v.sort();
    v
}

fn robot_names(prefix: &str, n: usize, fleet: bool) -> Vec<String> {
    let mut v: Vec<String> =
        (0..n).map(|i| if fleet { format!("{prefix}[{i}]") } else { format!("{prefix}-{i}") }).collect();
    v.sort();
    v
}

/// The driver's `plant `NAME` …` log lines from line `from` on, of robots starting with `prefix`, containing `what`.
fn plant_log(
    driver: &Proc,
    from: usize,
    prefix: &str,
    what: &'static str,
    count: usize,
    secs: u64,
) -> Vec<(Instant, String)> {
    let head = format!("plant `{prefix}");
    let lines = driver.collect(from, |l| l.starts_with("log ") && l.contains(&head) && l.contains(what), count, secs);
    lines
        .into_iter()
        .map(|(t, l)| {
            let name = l.split('`').nth(1).expect("robot name").to_string();
            (t, format!("log {name}"))
        })
        .collect()
}

#[test]
fn three_hosts_through_a_zenoh_router() {
    let tag = format!("sbnet-{}", std::process::id());
    let [nr, na, nb, nc, nf] = ["r", "a", "b", "c", "f"].map(|h| format!("{tag}-{h}"));
    let mut hosts = Hosts { names: Vec::new(), children: Vec::new() };
    sweep_stale();
    if let Err(e) = ip(&["netns", "add", &nr]) {
        eprintln!("SKIPPED three_hosts_through_a_zenoh_router: `ip netns add` failed here (needs root): {e}");
        return;
    }
    hosts.names.push(nr.clone());
    let _w = watchdog(240, vec![nr.clone(), na.clone(), nb.clone(), nc.clone(), nf.clone()]);
    for ns in [&na, &nb, &nc, &nf] {
        ip_ok(&["netns", "add", ns]);
        hosts.names.push(ns.clone());
    }
    for ns in [&nr, &na, &nb, &nc, &nf] {
        ip_ok(&["-n", ns, "link", "set", "lo", "up"]);
    }
    // One subnet per host, 10.213.<k>.0/24: the router host has .1, the host .2.
    let pid = std::process::id();
    let link = |k: u32| format!("sb{pid}h{k}");
    for (k, ns) in [(1, &na), (2, &nb), (3, &nc), (4, &nf)] {
        let (rside, hside) = (format!("sb{pid}r{k}"), link(k));
        ip_ok(&["link", "add", &rside, "netns", &nr, "type", "veth", "peer", "name", &hside, "netns", ns]);
        ip_ok(&["-n", &nr, "addr", "add", &format!("10.213.{k}.1/24"), "dev", &rside]);
        ip_ok(&["-n", ns, "addr", "add", &format!("10.213.{k}.2/24"), "dev", &hside]);
        ip_ok(&["-n", &nr, "link", "set", &rside, "up"]);
        ip_ok(&["-n", ns, "link", "set", &hside, "up"]);
    }
    let t0 = Instant::now();

    // The router host: one listener on each subnet.
    let mut router = start_router(&mut hosts, &nr);
    let up = router.expect_line("router ", 30);
    eprintln!("netns: {up}");
    let (ra, rb, rc, rf) = ("tcp/10.213.1.1:7447", "tcp/10.213.2.1:7447", "tcp/10.213.3.1:7447", "tcp/10.213.4.1:7447");

    // Two plant hosts, 50 robots each, and a fleet host (one fleet of 20 robots).
    let robots = ROBOTS.to_string();
    let plant_a = serve_host(&mut hosts, &na, "plant-a", ra, "nsa", &["--robots", &robots]);
    let plant_b = serve_host(&mut hosts, &nb, "plant-b", rb, "nsb", &["--robots", &robots]);
    let _plant_f = serve_host(&mut hosts, &nf, "plant-f", rf, "nsf", &["--fleet", "--threads", "1"]);
    eprintln!("netns: the plant hosts serving after {:.1} s", t0.elapsed().as_secs_f64());
    let pid_b = spherebot_pid(&nb);

    // The controller host: 100 controllers and the fleet's, driving, bit-identical to the library.
    let driver_args: Vec<String> = [env!("CARGO_BIN_EXE_netns_driver"), rc, "nsa", "nsb", "nsf"]
        .iter()
        .map(|s| s.to_string())
        .chain([ROBOTS.to_string(), FLEET_ROBOTS.to_string(), PAUSE_MS.to_string()])
        .collect();
    let mut driver = spawn_in(&mut hosts, &nc, None, &driver_args, "controller host");
    driver.expect_line("driving", 120);
    eprintln!("netns: {} robots and a fleet of {FLEET_ROBOTS} driving", 2 * ROBOTS);

    // `spherebot list` on the controller host shows both plant hosts' robots.
    let (rows, summary) = list(&nc, rc);
    assert_eq!(summary, format!("{} robots alive, 2 plant sessions, 2 hosts", 2 * ROBOTS), "{rows:#?}");
    let zid_a = check_host(&rows, "nsa", "plant-a", "10.213.1.2");
    let zid_b = check_host(&rows, "nsb", "plant-b", "10.213.2.2");
    assert_ne!(zid_a, zid_b);
    eprintln!("netns: list: {summary} (A {zid_a}, B {zid_b}); rows {:?} … {:?}", rows[0], rows[rows.len() - 1]);

    // Fault 1, the router: SIGKILLed mid-drive, down 2 s, started again on
    // the same addresses. Plants and controllers are not restarted; their
    // sessions reconnect and the drive goes on.
    let from = driver.len();
    let t_kill = Instant::now();
    let _ = Command::new("kill").args(["-KILL", &spherebot_pid(&nr)]).status();
    driver.say("mark router abf");
    let _ = wait_bounded(&mut hosts.children[router.child], 10);
    std::thread::sleep(Duration::from_secs(2).saturating_sub(t_kill.elapsed()));
    let t_start = Instant::now();
    router = start_router(&mut hosts, &nr);
    let (t_up, up) = router.expect_at("router ", 30);
    let (t_res, _) = driver.expect_at("resumed router ", 60);
    let left = driver.collect(from, |l| l.starts_with("log ") && l.contains("left the bus"), 0, 0).len();
    let back = driver.collect(from, |l| l.starts_with("log ") && l.contains("is back on the bus"), 0, 0).len();
    eprintln!(
        "netns: router SIGKILLed mid-drive, restarted {:.2} s later ({up} after {:.2} s); drive resumed (every \
         controller 2 steps on) {:.2} s after the restart, {:.2} s after the kill; {left} controllers logged the \
         plant gone, {back} back",
        secs(t_kill, t_start),
        secs(t_start, t_up),
        secs(t_start, t_res),
        secs(t_kill, t_res)
    );
    assert_eq!(spherebot_pid(&nb), pid_b, "plant B is the same process");

    // Fault 2, a link outage longer than the lease: host B's link down for
    // LEASE + 3 s. The router drops B's session (B's lease), B drops the
    // router's (its 4 s lease); both reconnect once the link is up. B's
    // controllers (timeout 30 s) wait, re-send the same seq, go on.
    let p0 = progress(&mut driver);
    std::thread::sleep(Duration::from_secs(1));
    let p1 = progress(&mut driver);
    let from = driver.len();
    let t_down = Instant::now();
    ip_ok(&["-n", &nb, "link", "set", &link(2), "down"]);
    driver.say("mark outage-others af");
    let (t_others, _) = driver.expect_at("resumed outage-others ", 30);
    // A's progress every 200 ms until LEASE + 3 s after the cut: the rate
    // before the router drops B, after it, and A's longest stall.
    let mut samples = vec![p1];
    while t_down.elapsed() < LEASE + Duration::from_secs(3) {
        std::thread::sleep(Duration::from_millis(200));
        samples.push(progress(&mut driver));
    }
    let gone_b = plant_log(&driver, from, "nsb-", "left the bus", ROBOTS, LEASE.as_secs() + 20);
    let t_dropped = gone_b.iter().map(|(t, _)| *t).min().expect("B's controllers saw the plant go");
    let rate = |a: &(Instant, [u64; 3]), b: &(Instant, [u64; 3])| (b.1[0] - a.1[0]) as f64 / secs(a.0, b.0);
    let split = samples.iter().position(|s| s.0 >= t_dropped).unwrap_or(samples.len() - 1).max(1);
    let last = samples.len() - 1;
    let rates = [rate(&p0, &p1), rate(&samples[0], &samples[split - 1]), rate(&samples[split - 1], &samples[last])];
    // The longest time A's count stood still (between samples that saw it move).
    let mut stall = 0.0f64;
    let mut moved = samples[0];
    for s in &samples[1..] {
        if s.1[0] > moved.1[0] {
            stall = stall.max(secs(moved.0, s.0));
            moved = *s;
        }
    }
    stall = stall.max(secs(moved.0, samples[last].0));
    eprintln!(
        "netns: A's steps/s before the outage {:.0}, in it until the router dropped B ({:.2} s after the cut) {:.0}, \
         after {:.0} (to {:.2} s); A's longest stall {stall:.2} s ({} samples)",
        rates[0],
        secs(t_down, t_dropped),
        rates[1],
        rates[2],
        secs(t_down, samples[last].0),
        samples.len()
    );
    // Commands queued for the silent host B must not hold up A's on the same
    // controller session and router: they once did, and A's robots stopped
    // until B was dropped. The router's drop of B's session itself can hold
    // A up for a moment (a clean-clone CI run on 2 loaded cores saw A at 186
    // steps/s in the 2 s after it); that is bounded, not a stop.
    assert!(
        rates[1] > 0.5 * rates[0],
        "A's robots slowed down by B's outage before the router dropped B (steps/s before, during, after): {rates:?}"
    );
    assert!(stall < 5.0, "A's robots stood still {stall:.2} s during B's outage (steps/s {rates:?})");
    let t_link = Instant::now();
    ip_ok(&["-n", &nb, "link", "set", &link(2), "up"]);
    driver.say("mark outage b");
    let (t_res, _) = driver.expect_at("resumed outage ", 60);
    let back_b = plant_log(&driver, from, "nsb-", "is back on the bus", ROBOTS, 10);
    assert_eq!(names(&gone_b, 1), robot_names("nsb", ROBOTS, false), "every B controller saw its plant go");
    assert_eq!(names(&back_b, 1), robot_names("nsb", ROBOTS, false), "and come back");
    let (g0, g1) = span(t_down, &gone_b);
    eprintln!(
        "netns: host B's link down {:.2} s (lease {} s): A and the fleet stepped on ({:.2} s after the cut); B's \
         controllers saw the plant go {g0:.2} … {g1:.2} s after the cut and back {:.2} … {:.2} s after the link came \
         up; drive resumed {:.2} s after the link came up",
        secs(t_down, t_link),
        LEASE.as_secs(),
        secs(t_down, t_others),
        span(t_link, &back_b).0,
        span(t_link, &back_b).1,
        secs(t_link, t_res)
    );
    assert_eq!(spherebot_pid(&nb), pid_b, "plant B is the same process after the outage");
    let (rows, summary) = list(&nc, rc);
    assert_eq!(summary, format!("{} robots alive, 2 plant sessions, 2 hosts", 2 * ROBOTS), "{rows:#?}");
    assert_eq!(check_host(&rows, "nsb", "plant-b", "10.213.2.2"), zid_b, "plant B's session is the same");

    // Fault 3, lost hosts: host A (50 robots) and the fleet host die
    // mid-drive without a word (their links cut, then their processes
    // SIGKILLed): the router drops them after their lease; every controller
    // reports its robot lost within the lease + 2 s, its rows kept.
    let from = driver.len();
    let t_cut = Instant::now();
    ip_ok(&["-n", &na, "link", "set", &link(1), "down"]);
    ip_ok(&["-n", &nf, "link", "set", &link(4), "down"]);
    drop(plant_a);
    kill_ns(&na);
    kill_ns(&nf);
    let lost_a = driver.collect(from, |l| l.starts_with("lost nsa-"), ROBOTS, 60);
    let lost_f = driver.collect(from, |l| l.starts_with("lost nsf["), FLEET_ROBOTS, 60);
    assert_eq!(names(&lost_a, 1), robot_names("nsa", ROBOTS, false), "each of host A's robots reported once");
    assert_eq!(names(&lost_f, 1), robot_names("nsf", FLEET_ROBOTS, true), "each robot of the fleet reported once");
    // The warnings (at once when the router dropped the host): informative, the errors are the report.
    let gone_a = plant_log(&driver, from, "nsa-", "left the bus", 0, 0);
    let bound = (LEASE + Duration::from_secs(2)).as_secs_f64();
    let ((w0, w1), (e0, e1), (f0, f1)) = (span(t_cut, &gone_a), span(t_cut, &lost_a), span(t_cut, &lost_f));
    let warned = match gone_a.len() {
        0 => "none of A's controllers warned `left the bus` before its timeout".to_string(),
        k => format!("{k} of A's controllers warned `left the bus` {w0:.2} … {w1:.2} s after"),
    };
    let kinds =
        |v: &[(Instant, String)], k: &str| v.iter().filter(|(_, l)| l.split_whitespace().nth(3) == Some(k)).count();
    eprintln!(
        "netns: hosts A and F lost mid-drive (links cut, processes SIGKILLed): {warned}; errors {e0:.2} … {e1:.2} \
         s after (PlantGone {}, Timeout {}); the fleet's 20 robots each reported {f0:.2} … {f1:.2} s after \
         (PlantGone {}, Timeout {}); bound lease + 2 s = {bound:.0} s",
        kinds(&lost_a, "PlantGone"),
        kinds(&lost_a, "Timeout"),
        kinds(&lost_f, "PlantGone"),
        kinds(&lost_f, "Timeout"),
    );
    eprintln!("netns: e.g. {}", lost_a[0].1);
    assert!(e1 <= bound && f1 <= bound, "a lost host is reported within the lease + 2 s");
    let lost_steps: std::collections::HashMap<String, u64> = lost_a
        .iter()
        .chain(&lost_f)
        .map(|(_, l)| {
            let w: Vec<&str> = l.split_whitespace().collect();
            (w[1].to_string(), w[2].parse().expect("steps"))
        })
        .collect();
    let (rows, summary) = list(&nc, rc);
    assert_eq!(summary, format!("{ROBOTS} robots alive, 1 plant session, 1 host"), "{rows:#?}");
    assert_eq!(check_host(&rows, "nsb", "plant-b", "10.213.2.2"), zid_b);

    // Host A again: a new plant process, picked up by its controllers (PlantRestarted, reset).
    ip_ok(&["-n", &na, "link", "set", &link(1), "up"]);
    let _plant_a = serve_host(&mut hosts, &na, "plant-a", ra, "nsa", &["--robots", &robots]);
    let from = driver.len();
    driver.say("restarted");
    driver.expect_line("driving again", 120);
    let restarted = driver.collect(from, |l| l.starts_with("restarted nsa-"), ROBOTS, 0);
    assert_eq!(names(&restarted, 1), robot_names("nsa", ROBOTS, false));
    let (rows, summary) = list(&nc, rc);
    assert_eq!(summary, format!("{} robots alive, 2 plant sessions, 2 hosts", 2 * ROBOTS), "{rows:#?}");
    let zid_a2 = check_host(&rows, "nsa", "plant-a", "10.213.1.2");
    assert_ne!(zid_a2, zid_a, "the restarted plant has a new session");
    assert_eq!(check_host(&rows, "nsb", "plant-b", "10.213.2.2"), zid_b);
    eprintln!("netns: host A restarted: its 50 controllers got PlantRestarted, reset and drive again");

    // The end: every row of every run, recomputed with the library here.
    let from = driver.len();
    driver.say("stop");
    driver.expect_line("stopped", 60);
    let mut runs: Vec<(String, u32, u32, u32, u64, u64)> = driver
        .collect(from, |l| l.starts_with("rows "), 2 * ROBOTS + ROBOTS + FLEET_ROBOTS, 0)
        .into_iter()
        .map(|(_, l)| {
            let w: Vec<&str> = l.split_whitespace().collect();
            assert_eq!(w.len(), 8, "{l}");
            assert_eq!(w[5], "1", "{l}: the plant's session changed within the run");
            let hash = u64::from_str_radix(w[7], 16).expect("hash");
            (
                w[1].to_string(),
                w[2].parse().unwrap(),
                w[3].parse().unwrap(),
                w[4].parse().unwrap(),
                w[6].parse().unwrap(),
                hash,
            )
        })
        .collect();
    runs.sort();
    let want: Vec<(String, u32)> = robot_names("nsa", ROBOTS, false)
        .into_iter()
        .flat_map(|n| [(n.clone(), 1), (n, 2)])
        .chain(robot_names("nsb", ROBOTS, false).into_iter().map(|n| (n, 1)))
        .chain(robot_names("nsf", FLEET_ROBOTS, true).into_iter().map(|n| (n, 1)))
        .collect();
    let mut got: Vec<(String, u32)> = runs.iter().map(|r| (r.0.clone(), r.3)).collect();
    got.sort();
    let mut want = want;
    want.sort();
    assert_eq!(got, want, "one rows line per robot and run");
    for (name, _, _, run, n, _) in &runs {
        if let Some(&k) = lost_steps.get(name) {
            if *run == 1 {
                assert_eq!(*n, k, "{name}: every row before the loss kept");
            }
        }
    }
    let t_check = Instant::now();
    let bad: Vec<String> = std::thread::scope(|s| {
        let chunks: Vec<_> = runs
            .chunks(runs.len().div_ceil(2))
            .map(|c| {
                s.spawn(move || {
                    c.iter()
                        .filter(|(_, r_dt, r_in, _, n, hash)| library_rows(*r_dt, *r_in, *n).hash != *hash)
                        .map(|r| format!("{} run {}", r.0, r.3))
                        .collect::<Vec<_>>()
                })
            })
            .collect();
        chunks.into_iter().flat_map(|h| h.join().expect("check")).collect()
    });
    assert!(bad.is_empty(), "rows not bit-identical to the library: {bad:?}");
    let total: u64 = runs.iter().map(|r| r.4).sum();
    eprintln!(
        "netns: {} runs, {total} rows, every one bit-identical to the library, none lost or twice (checked in {:.1} s)",
        runs.len(),
        t_check.elapsed().as_secs_f64()
    );
    let st = wait_bounded(&mut hosts.children[driver.child], 30);
    assert!(st.success(), "controller host exited with {st}: {}", driver.log());

    // Plant B (through the router restart and its outage) stepped each step
    // exactly once: its steps are the rows; the replies beyond (reset, steps,
    // the last get) are duplicates answered from the stored reply.
    let _ = Command::new("kill").args(["-TERM", &pid_b]).status();
    let st = wait_bounded(&mut hosts.children[plant_b.child], 30);
    assert!(st.success(), "plant B exited with {st}: {}", plant_b.log());
    let log_b = plant_b.log();
    let mut dups = 0;
    for (name, _, _, _, n, _) in runs.iter().filter(|r| r.0.starts_with("nsb-")) {
        let line = log_b
            .lines()
            .find(|l| l.starts_with(&format!("[{name}] stopped after ")))
            .unwrap_or_else(|| panic!("no summary of {name}: {log_b}"));
        let w: Vec<&str> = line.split_whitespace().collect();
        let (replies, steps): (u64, u64) = (w[3].parse().expect("replies"), w[5].parse().expect("steps"));
        assert_eq!(steps, *n, "{name}: the plant stepped each step once: {line}");
        assert!(replies >= n + 2, "{line}");
        dups += replies - n - 2;
    }
    eprintln!(
        "netns: plant B stepped each of its robots' steps once; {dups} duplicates answered from the stored reply"
    );

    // The router stops cleanly on SIGTERM.
    // (To the router itself: `timeout`, its parent, would pass a signal on
    // twice, to it and to its process group, and a second signal ends the
    // router at once with status 1.)
    let _ = Command::new("kill").args(["-TERM", &spherebot_pid(&nr)]).status();
    let st = wait_bounded(&mut hosts.children[router.child], 30);
    assert!(st.success(), "router exited with {st} on SIGTERM: {}", router.log());
    let t1 = Instant::now();
    while !router.log().contains("stopped") && t1.elapsed() < Duration::from_secs(5) {
        std::thread::sleep(Duration::from_millis(20));
    }
    assert!(router.log().contains(" stopped"), "router stderr: {}", router.log());
    eprintln!("netns: done in {:.1} s", t0.elapsed().as_secs_f64());
}

fn wait_bounded(c: &mut Child, secs: u64) -> std::process::ExitStatus {
    let t0 = Instant::now();
    loop {
        if let Some(st) = c.try_wait().expect("try_wait") {
            return st;
        }
        assert!(t0.elapsed() < Duration::from_secs(secs), "process {} did not exit within {secs} s", c.id());
        std::thread::sleep(Duration::from_millis(20));
    }
}
