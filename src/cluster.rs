//! Jobs on a Ray cluster through its Job Submission REST API (the head's dashboard, `http://HEAD:8265`):
//! submit a shell command as a job (`POST /api/jobs/`, with `entrypoint_num_cpus` so that jobs spread over
//! the nodes), poll it (`GET /api/jobs/ID`), read its output (`GET /api/jobs/ID/logs`), stop it. Ray runs
//! and places the jobs; this only submits, waits, resubmits a failed one and collects the logs. With Ray's
//! token authentication on (Ray >= 2.52), the token is sent as `Authorization: Bearer`: from `RAY_AUTH_TOKEN`,
//! else the file `RAY_AUTH_TOKEN_PATH` names, else `~/.ray/auth_token` (where `ray get-auth-token
//! --generate` puts it). Plain HTTP/1.1 over TCP (a dashboard reached over TLS needs a tunnel).

use anyhow::Context;
use serde_json::Value;
use std::io::{Read, Write};
use std::net::{TcpStream, ToSocketAddrs};
use std::time::{Duration, Instant};

/// A Ray cluster's job server.
#[derive(Debug, Clone)]
pub struct RayCluster {
    host: String,
    port: u16,
    token: Option<String>,
}

/// What Ray says of a job.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum JobState {
    Pending,
    Running,
    Succeeded,
    Failed,
    Stopped,
}

/// One job to run: a shell command.
#[derive(Debug, Clone)]
pub struct Task {
    /// A name for messages and the submission id's stem.
    pub name: String,
    pub entrypoint: String,
}

impl RayCluster {
    /// `http://HOST[:PORT]` (port 8265 if none).
    pub fn new(url: &str) -> anyhow::Result<Self> {
        let rest = url
            .strip_prefix("http://")
            .ok_or_else(|| anyhow::anyhow!("--ray `{url}`: expected http://HOST[:PORT] (the head's dashboard)"))?;
        let hostport = rest.trim_end_matches('/');
        anyhow::ensure!(!hostport.is_empty() && !hostport.contains('/'), "--ray `{url}`: expected http://HOST[:PORT]");
        let (host, port) = match hostport.rsplit_once(':') {
            Some((h, p)) => (h.to_string(), p.parse().map_err(|_| anyhow::anyhow!("--ray `{url}`: bad port `{p}`"))?),
            None => (hostport.to_string(), 8265),
        };
        Ok(Self { host, port, token: token_from_env(|k| std::env::var(k).ok())? })
    }

    /// One HTTP request; the status and the JSON body (Null if empty or not JSON).
    fn request(&self, method: &str, path: &str, body: Option<&Value>) -> anyhow::Result<(u16, Value)> {
        let addr = (self.host.as_str(), self.port)
            .to_socket_addrs()
            .with_context(|| format!("resolving {}:{}", self.host, self.port))?
            .next()
            .ok_or_else(|| anyhow::anyhow!("{}:{}: no address", self.host, self.port))?;
        let mut s = TcpStream::connect_timeout(&addr, Duration::from_secs(10))
            .with_context(|| format!("connecting to the Ray job server at {addr}"))?;
        s.set_read_timeout(Some(Duration::from_secs(60)))?;
        let payload = body.map(|b| b.to_string()).unwrap_or_default();
        let mut head = format!(
            "{method} {path} HTTP/1.1\r\nHost: {}:{}\r\nConnection: close\r\nAccept: application/json\r\n",
            self.host, self.port
        );
        if let Some(t) = &self.token {
            head.push_str(&format!("Authorization: Bearer {t}\r\n"));
        }
        if body.is_some() {
            head.push_str(&format!("Content-Type: application/json\r\nContent-Length: {}\r\n", payload.len()));
        }
        head.push_str("\r\n");
        s.write_all(head.as_bytes())?;
        s.write_all(payload.as_bytes())?;
        let mut raw = Vec::new();
        s.read_to_end(&mut raw).with_context(|| format!("reading the answer to {method} {path}"))?;
        let (status, body) = parse_response(&raw).with_context(|| format!("the answer to {method} {path}"))?;
        Ok((status, serde_json::from_slice(&body).unwrap_or(Value::Null)))
    }

    fn expect_ok(&self, method: &str, path: &str, body: Option<&Value>) -> anyhow::Result<Value> {
        let (status, v) = self.request(method, path, body)?;
        match status {
            200..=299 => Ok(v),
            401 | 403 => anyhow::bail!(
                "{method} {path}: {status}: the Ray cluster wants its token (RAY_AUTH_TOKEN, RAY_AUTH_TOKEN_PATH or \
                 ~/.ray/auth_token)"
            ),
            _ => anyhow::bail!("{method} {path}: HTTP {status}: {v}"),
        }
    }

    /// Submits `entrypoint` as job `id`, reserving `num_cpus` for it.
    pub fn submit(&self, id: &str, entrypoint: &str, num_cpus: f64) -> anyhow::Result<()> {
        let body = serde_json::json!({
            "entrypoint": entrypoint,
            "submission_id": id,
            "entrypoint_num_cpus": num_cpus,
            "metadata": {"submitted_by": "lure"},
        });
        self.expect_ok("POST", "/api/jobs/", Some(&body)).map(|_| ())
    }

    /// A job's state and Ray's message about it.
    pub fn state(&self, id: &str) -> anyhow::Result<(JobState, String)> {
        let v = self.expect_ok("GET", &format!("/api/jobs/{id}"), None)?;
        let state = match v["status"].as_str().unwrap_or("") {
            "PENDING" => JobState::Pending,
            "RUNNING" => JobState::Running,
            "SUCCEEDED" => JobState::Succeeded,
            "FAILED" => JobState::Failed,
            "STOPPED" => JobState::Stopped,
            other => anyhow::bail!("job {id}: unknown status `{other}` ({v})"),
        };
        Ok((state, v["message"].as_str().unwrap_or("").to_string()))
    }

    /// A job's output so far (stdout and stderr). Just after a job ends its log can be a moment away (the
    /// server answers 500): asked again for up to 10 s.
    pub fn logs(&self, id: &str) -> anyhow::Result<String> {
        let path = format!("/api/jobs/{id}/logs");
        let t0 = Instant::now();
        loop {
            let (status, v) = self.request("GET", &path, None)?;
            if (200..300).contains(&status) {
                return Ok(v["logs"].as_str().unwrap_or("").to_string());
            }
            if status < 500 || t0.elapsed() > Duration::from_secs(10) {
                return self.expect_ok("GET", &path, None).map(|v| v["logs"].as_str().unwrap_or("").to_string());
            }
            std::thread::sleep(Duration::from_millis(250));
        }
    }

    pub fn stop(&self, id: &str) -> anyhow::Result<()> {
        self.expect_ok("POST", &format!("/api/jobs/{id}/stop"), None).map(|_| ())
    }

    /// Runs every task as a job, `num_cpus` each, resubmitting a failed or stopped one up to `retries` times,
    /// until each has succeeded once. `progress` hears of every change. (Results travel by files the tasks
    /// write on a path the nodes share: a job's log is not always to be had, e.g. from a second node on one
    /// machine.)
    pub fn run_all(
        &self,
        tasks: &[Task],
        num_cpus: f64,
        retries: u32,
        mut progress: impl FnMut(&str),
    ) -> anyhow::Result<()> {
        // Unique per run, so that reruns against the same cluster never collide.
        let run = format!("{:x}", std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH)?.as_millis());
        let mut tries = vec![0u32; tasks.len()];
        let mut ids: Vec<String> = Vec::new();
        for (i, t) in tasks.iter().enumerate() {
            let id = format!("lure-{run}-{}-t0", sanitize(&t.name));
            self.submit(&id, &t.entrypoint, num_cpus).with_context(|| format!("submitting {}", t.name))?;
            progress(&format!("{}: submitted as {id}", t.name));
            ids.push(id);
            tries[i] = 0;
        }
        let mut done = vec![false; tasks.len()];
        let mut last: Vec<Option<JobState>> = vec![None; tasks.len()];
        let started = Instant::now();
        while done.iter().any(|d| !d) {
            std::thread::sleep(Duration::from_millis(500));
            for (i, t) in tasks.iter().enumerate() {
                if done[i] {
                    continue;
                }
                let (state, message) = self.state(&ids[i])?;
                if last[i] != Some(state) {
                    progress(&format!("{}: {state:?} ({:.0} s) {message}", t.name, started.elapsed().as_secs_f64()));
                    last[i] = Some(state);
                }
                match state {
                    JobState::Succeeded => done[i] = true,
                    JobState::Failed | JobState::Stopped => {
                        let tail = self.logs(&ids[i]).unwrap_or_default();
                        let tail: String = tail
                            .lines()
                            .rev()
                            .take(5)
                            .collect::<Vec<_>>()
                            .into_iter()
                            .rev()
                            .collect::<Vec<_>>()
                            .join("\n");
                        anyhow::ensure!(
                            tries[i] < retries,
                            "{} failed {} times; its last job {}: {message}\n{tail}",
                            t.name,
                            tries[i] + 1,
                            ids[i]
                        );
                        tries[i] += 1;
                        let id = format!("lure-{run}-{}-t{}", sanitize(&t.name), tries[i]);
                        progress(&format!("{}: {state:?}, retrying as {id} ({message})", t.name));
                        self.submit(&id, &t.entrypoint, num_cpus)?;
                        ids[i] = id;
                        last[i] = None;
                    }
                    JobState::Pending | JobState::Running => {}
                }
            }
        }
        Ok(())
    }
}

/// The token: `RAY_AUTH_TOKEN`, else the file at `RAY_AUTH_TOKEN_PATH` (which must read), else
/// `~/.ray/auth_token` if there is one, else none.
fn token_from_env(get: impl Fn(&str) -> Option<String>) -> anyhow::Result<Option<String>> {
    if let Some(t) = get("RAY_AUTH_TOKEN").filter(|t| !t.trim().is_empty()) {
        return Ok(Some(t.trim().to_string()));
    }
    if let Some(p) = get("RAY_AUTH_TOKEN_PATH").filter(|p| !p.is_empty()) {
        let t = std::fs::read_to_string(&p).with_context(|| format!("RAY_AUTH_TOKEN_PATH={p}: reading the token"))?;
        anyhow::ensure!(!t.trim().is_empty(), "RAY_AUTH_TOKEN_PATH={p}: the file is empty");
        return Ok(Some(t.trim().to_string()));
    }
    let home = get("HOME").map(std::path::PathBuf::from);
    Ok(home
        .map(|h| h.join(".ray/auth_token"))
        .and_then(|p| std::fs::read_to_string(p).ok())
        .map(|t| t.trim().to_string())
        .filter(|t| !t.is_empty()))
}

fn sanitize(name: &str) -> String {
    name.chars().map(|c| if c.is_ascii_alphanumeric() || c == '-' { c } else { '-' }).collect()
}

/// An HTTP/1.1 response: its status and body (de-chunked).
fn parse_response(raw: &[u8]) -> anyhow::Result<(u16, Vec<u8>)> {
    let end = raw.windows(4).position(|w| w == b"\r\n\r\n").ok_or_else(|| anyhow::anyhow!("no HTTP header"))?;
    let head = std::str::from_utf8(&raw[..end]).map_err(|_| anyhow::anyhow!("an HTTP header that is not text"))?;
    let mut lines = head.lines();
    let status_line = lines.next().unwrap_or("");
    let status: u16 = status_line
        .split_whitespace()
        .nth(1)
        .and_then(|s| s.parse().ok())
        .ok_or_else(|| anyhow::anyhow!("not an HTTP status line: `{status_line}`"))?;
    let chunked = lines.any(|l| {
        let l = l.to_ascii_lowercase();
        l.starts_with("transfer-encoding:") && l.contains("chunked")
    });
    let body = &raw[end + 4..];
    if !chunked {
        return Ok((status, body.to_vec()));
    }
    let (mut out, mut rest) = (Vec::new(), body);
    loop {
        let nl = rest.windows(2).position(|w| w == b"\r\n").ok_or_else(|| anyhow::anyhow!("a truncated chunk"))?;
        let size_text = std::str::from_utf8(&rest[..nl]).unwrap_or("").split(';').next().unwrap_or("").trim();
        let size =
            usize::from_str_radix(size_text, 16).map_err(|_| anyhow::anyhow!("a bad chunk size `{size_text}`"))?;
        rest = &rest[nl + 2..];
        if size == 0 {
            return Ok((status, out));
        }
        anyhow::ensure!(rest.len() >= size, "a truncated chunk");
        out.extend_from_slice(&rest[..size]);
        rest = rest.get(size + 2..).unwrap_or(&[]);
    }
}

/// A command line as `sh` reads it: each argument single-quoted.
pub fn shell_words(args: &[String]) -> String {
    args.iter()
        .map(|a| {
            if !a.is_empty() && a.chars().all(|c| c.is_ascii_alphanumeric() || "-_./=:,@%+".contains(c)) {
                a.clone()
            } else {
                format!("'{}'", a.replace('\'', "'\\''"))
            }
        })
        .collect::<Vec<_>>()
        .join(" ")
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::collections::HashMap;

    #[test]
    fn responses_plain_and_chunked_parse() {
        let r = b"HTTP/1.1 200 OK\r\nContent-Type: application/json\r\n\r\n{\"a\":1}";
        assert_eq!(parse_response(r).unwrap(), (200, b"{\"a\":1}".to_vec()));
        let r = b"HTTP/1.1 404 Not Found\r\nTransfer-Encoding: chunked\r\n\r\n4\r\n{\"a\"\r\n3\r\n:1}\r\n0\r\n\r\n";
        assert_eq!(parse_response(r).unwrap(), (404, b"{\"a\":1}".to_vec()));
        assert!(parse_response(b"garbage").is_err());
        assert!(parse_response(b"HTTP/1.1 200 OK\r\nTransfer-Encoding: chunked\r\n\r\nzz\r\n").is_err());
    }

    #[test]
    fn urls_tokens_and_words() {
        let c = RayCluster::new("http://10.0.0.5:8265/").unwrap();
        assert_eq!((c.host.as_str(), c.port), ("10.0.0.5", 8265));
        assert_eq!(RayCluster::new("http://head").unwrap().port, 8265);
        for bad in ["https://head:8265", "head:8265", "http://head:x", "http://"] {
            assert!(RayCluster::new(bad).is_err(), "{bad}");
        }
        let env = |pairs: &[(&str, &str)]| {
            let m: HashMap<String, String> = pairs.iter().map(|(k, v)| (k.to_string(), v.to_string())).collect();
            move |k: &str| m.get(k).cloned()
        };
        assert_eq!(token_from_env(env(&[("RAY_AUTH_TOKEN", " abc\n")])).unwrap().as_deref(), Some("abc"));
        let e = token_from_env(env(&[("RAY_AUTH_TOKEN_PATH", "/no/such/token")])).unwrap_err().to_string();
        assert!(e.contains("RAY_AUTH_TOKEN_PATH=/no/such/token"), "{e}");
        assert_eq!(token_from_env(env(&[("HOME", "/no/such/home")])).unwrap(), None);
        let w = shell_words(&["lure".into(), "--set".into(), "nav.eval_scales=[1.0]".into(), "it's".into()]);
        assert_eq!(w, "lure --set 'nav.eval_scales=[1.0]' 'it'\\''s'");
    }
}
