//! Several hosts through a Zenoh router, with Linux network namespaces as the
//! hosts: a router host, two plant hosts (`spherebot serve --robots 50`
//! each, Zenoh client mode to the router) and a controller host
//! (`netns_driver`: 100 controllers in one process, compared bit for bit
//! with the library). Each plant host and the controller host has its own
//! subnet with the router host (a veth pair), and nothing else: the router
//! routes between them. Addresses exist only inside the namespaces made
//! here (named `sbnet-<pid>-…`, so runs never collide); everything is torn
//! down by a guard, also on failure, and by the watchdog before it aborts; a
//! later run removes namespaces left by a run that was killed.
//!
//! Scenario: `spherebot list` shows the 100 robots of both plant hosts;
//! host A's processes are SIGKILLed: its controllers get the bus client's
//! errors (`PlantGone`, `Timeout`), host B's robots step on (bit-identical),
//! `list` shows only B's; host A is restarted: its controllers get
//! `PlantRestarted`, reset and step on (bit-identical); the router stops
//! cleanly on SIGTERM.
//!
//! Needs root (CI runs as root). Skips, saying so, only where `ip netns add`
//! itself fails.

use spherebot_tests::spherebot_bin as bin;
use std::io::{BufRead, BufReader, Write};
use std::process::{Child, ChildStdin, Command, Stdio};
use std::sync::mpsc::{channel, Receiver};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

const ROBOTS: usize = 50;
const STEPS: u32 = 100;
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

/// A process started in a namespace: its stdout lines on a channel, its stderr collected.
struct Proc {
    lines: Receiver<String>,
    stderr: Arc<Mutex<String>>,
    stdin: Option<ChildStdin>,
    what: String,
}

impl Proc {
    fn log(&self) -> String {
        self.stderr.lock().expect("lock").clone()
    }

    /// The next stdout line starting with `prefix`, within `secs`.
    fn expect_line(&self, prefix: &str, secs: u64) -> String {
        let deadline = Instant::now() + Duration::from_secs(secs);
        loop {
            match self.lines.recv_timeout(deadline.saturating_duration_since(Instant::now())) {
                Ok(l) if l.starts_with(prefix) => return l,
                Ok(_) => {}
                Err(e) => panic!("{}: no line `{prefix}…` within {secs} s ({e}); stderr:\n{}", self.what, self.log()),
            }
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
    let (tx, lines) = channel();
    let out = child.stdout.take().expect("stdout");
    std::thread::spawn(move || {
        for line in BufReader::new(out).lines().map_while(Result::ok) {
            if tx.send(line).is_err() {
                break;
            }
        }
    });
    let stdin = child.stdin.take();
    hosts.children.push(child);
    Proc { lines, stderr, stdin, what: what.to_string() }
}

/// `spherebot serve` of 50 robots `PREFIX-0…` on a plant host, once all are up.
fn serve_host(hosts: &mut Hosts, ns: &str, hostname: &str, router: &str, prefix: &str) -> Proc {
    let args: Vec<String> = [bin().to_str().expect("path"), "serve", "--transport", "zenoh", "--zenoh-mode", "client"]
        .iter()
        .map(|s| s.to_string())
        .chain(["--endpoint".into(), router.into(), "--robot".into(), prefix.into()])
        .chain(["--robots".into(), ROBOTS.to_string(), "-q".into()])
        .collect();
    let p = spawn_in(hosts, ns, Some(hostname), &args, &format!("plant host {hostname}"));
    for _ in 0..ROBOTS {
        p.expect_line("serving ", 30);
    }
    p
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

#[test]
fn three_hosts_through_a_zenoh_router() {
    let tag = format!("sbnet-{}", std::process::id());
    let [nr, na, nb, nc] = ["r", "a", "b", "c"].map(|h| format!("{tag}-{h}"));
    let mut hosts = Hosts { names: Vec::new(), children: Vec::new() };
    sweep_stale();
    if let Err(e) = ip(&["netns", "add", &nr]) {
        eprintln!("SKIPPED three_hosts_through_a_zenoh_router: `ip netns add` failed here (needs root): {e}");
        return;
    }
    hosts.names.push(nr.clone());
    let _w = watchdog(240, vec![nr.clone(), na.clone(), nb.clone(), nc.clone()]);
    for ns in [&na, &nb, &nc] {
        ip_ok(&["netns", "add", ns]);
        hosts.names.push(ns.clone());
    }
    for ns in [&nr, &na, &nb, &nc] {
        ip_ok(&["-n", ns, "link", "set", "lo", "up"]);
    }
    // One subnet per host, 10.213.<k>.0/24: the router host has .1, the host .2.
    let pid = std::process::id();
    for (k, ns) in [(1, &na), (2, &nb), (3, &nc)] {
        let (rside, hside) = (format!("sb{pid}r{k}"), format!("sb{pid}h{k}"));
        ip_ok(&["link", "add", &rside, "netns", &nr, "type", "veth", "peer", "name", &hside, "netns", ns]);
        ip_ok(&["-n", &nr, "addr", "add", &format!("10.213.{k}.1/24"), "dev", &rside]);
        ip_ok(&["-n", ns, "addr", "add", &format!("10.213.{k}.2/24"), "dev", &hside]);
        ip_ok(&["-n", &nr, "link", "set", &rside, "up"]);
        ip_ok(&["-n", ns, "link", "set", &hside, "up"]);
    }
    let t0 = Instant::now();

    // The router host: one listener on each subnet.
    let mut args: Vec<String> =
        vec![bin().to_str().expect("path").into(), "router".into(), "--lease-ms".into(), "4000".into()];
    for k in 1..=3 {
        args.extend(["--listen".into(), format!("tcp/10.213.{k}.1:7447")]);
    }
    let router = spawn_in(&mut hosts, &nr, None, &args, "router");
    let up = router.expect_line("router ", 30);
    eprintln!("netns: {up}");
    let (ra, rb, rc) = ("tcp/10.213.1.1:7447", "tcp/10.213.2.1:7447", "tcp/10.213.3.1:7447");

    // Two plant hosts, 50 robots each.
    let plant_a = serve_host(&mut hosts, &na, "plant-a", ra, "nsa");
    let _plant_b = serve_host(&mut hosts, &nb, "plant-b", rb, "nsb");
    eprintln!("netns: both plant hosts serving after {:.1} s", t0.elapsed().as_secs_f64());

    // The controller host: 100 controllers, reset and stepped, bit-identical to the library.
    let driver_args: Vec<String> = [env!("CARGO_BIN_EXE_netns_driver"), rc, "nsa", "nsb"]
        .iter()
        .map(|s| s.to_string())
        .chain([ROBOTS.to_string(), STEPS.to_string()])
        .collect();
    let mut driver = spawn_in(&mut hosts, &nc, None, &driver_args, "controller host");
    eprintln!("netns: {}", driver.expect_line("phase1 ok", 120));

    // `spherebot list` on the controller host shows both plant hosts' robots.
    let (rows, summary) = list(&nc, rc);
    assert_eq!(summary, format!("{} robots alive, 2 plant sessions, 2 hosts", 2 * ROBOTS), "{rows:#?}");
    let zid_a = check_host(&rows, "nsa", "plant-a", "10.213.1.2");
    let zid_b = check_host(&rows, "nsb", "plant-b", "10.213.2.2");
    assert_ne!(zid_a, zid_b);
    eprintln!("netns: list: {summary} (A {zid_a}, B {zid_b}); rows {:?} … {:?}", rows[0], rows[rows.len() - 1]);

    // Host A's processes die (SIGKILL): its controllers fail, B's go on.
    drop(plant_a);
    kill_ns(&na);
    driver.say("killed");
    let p2 = driver.expect_line("phase2 ok", 120);
    eprintln!("netns: {p2}");
    let (rows, summary) = list(&nc, rc);
    assert_eq!(summary, format!("{ROBOTS} robots alive, 1 plant session, 1 host"), "{rows:#?}");
    assert_eq!(check_host(&rows, "nsb", "plant-b", "10.213.2.2"), zid_b);

    // Host A again: a new plant process, picked up by its controllers.
    let _plant_a = serve_host(&mut hosts, &na, "plant-a", ra, "nsa");
    driver.say("restarted");
    eprintln!("netns: {}", driver.expect_line("phase3 ok", 120));
    let (rows, summary) = list(&nc, rc);
    assert_eq!(summary, format!("{} robots alive, 2 plant sessions, 2 hosts", 2 * ROBOTS), "{rows:#?}");
    let zid_a2 = check_host(&rows, "nsa", "plant-a", "10.213.1.2");
    assert_ne!(zid_a2, zid_a, "the restarted plant has a new session");
    assert_eq!(check_host(&rows, "nsb", "plant-b", "10.213.2.2"), zid_b);

    // The driver ends by itself; the router stops cleanly on SIGTERM.
    let driver_child = hosts.children.len() - 2; // router, A, B, driver, A again
    let st = wait_bounded(&mut hosts.children[driver_child], 30);
    assert!(st.success(), "controller host exited with {st}: {}", driver.log());
    // (To the router itself: `timeout`, its parent, would pass a signal on
    // twice, to it and to its process group, and a second signal ends the
    // router at once with status 1.)
    let router_pid = ns_pids(&nr)
        .into_iter()
        .find(|p| std::fs::read_to_string(format!("/proc/{p}/comm")).is_ok_and(|c| c.trim() == "spherebot"))
        .expect("the router process");
    let _ = Command::new("kill").args(["-TERM", &router_pid]).status();
    let st = wait_bounded(&mut hosts.children[0], 30);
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
