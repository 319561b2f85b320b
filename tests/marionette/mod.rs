//! A headless Firefox driven over Marionette, its own remote protocol
//! (messages `LEN:JSON`, commands `[0, id, name, params]`, answers
//! `[1, id, error, result]`), so the viewer test needs no geckodriver.

use base64::Engine;
use serde_json::{json, Value};
use std::io::{Read, Write};
use std::net::TcpStream;
use std::path::Path;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

pub struct Firefox {
    child: Child,
    stream: TcpStream,
    id: u64,
}

impl Firefox {
    /// Start it on a fresh profile in `profile`, on a port of its choosing
    /// (it writes the port to `MarionetteActivePort`), and open a session.
    pub fn start(bin: &Path, profile: &Path) -> Firefox {
        std::fs::create_dir_all(profile).unwrap();
        std::fs::write(
            profile.join("user.js"),
            "user_pref(\"marionette.port\", 0);\n",
        )
        .unwrap();
        let child = Command::new(bin)
            .args(["--headless", "--marionette", "--no-remote", "--profile"])
            .arg(profile)
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .unwrap_or_else(|e| panic!("cannot start {}: {e}", bin.display()));
        let port_file = profile.join("MarionetteActivePort");
        let t0 = Instant::now();
        let port: u16 = loop {
            let text = std::fs::read_to_string(&port_file).unwrap_or_default();
            if let Ok(p) = text.trim().parse() {
                break p;
            }
            assert!(
                t0.elapsed() < Duration::from_secs(60),
                "Firefox wrote no Marionette port"
            );
            std::thread::sleep(Duration::from_millis(100));
        };
        let stream = TcpStream::connect(("127.0.0.1", port)).unwrap();
        stream
            .set_read_timeout(Some(Duration::from_secs(60)))
            .unwrap();
        let mut ff = Firefox {
            child,
            stream,
            id: 0,
        };
        let hello = ff.recv();
        assert_eq!(hello["applicationType"], "gecko", "{hello}");
        ff.cmd("WebDriver:NewSession", json!({}));
        ff
    }

    fn recv(&mut self) -> Value {
        let mut len = Vec::new();
        let mut b = [0u8; 1];
        loop {
            self.stream.read_exact(&mut b).unwrap();
            if b[0] == b':' {
                break;
            }
            len.push(b[0]);
        }
        let n: usize = String::from_utf8(len).unwrap().parse().unwrap();
        let mut body = vec![0u8; n];
        self.stream.read_exact(&mut body).unwrap();
        serde_json::from_slice(&body).unwrap()
    }

    /// Run a command; its result, or a panic with Firefox's error.
    fn cmd(&mut self, name: &str, params: Value) -> Value {
        self.id += 1;
        let msg = json!([0, self.id, name, params]).to_string();
        write!(self.stream, "{}:{msg}", msg.len()).unwrap();
        let r = self.recv();
        assert!(r[2].is_null(), "{name}: {}", r[2]);
        r[3].clone()
    }

    pub fn open(&mut self, url: &str) {
        self.cmd("WebDriver:Navigate", json!({ "url": url }));
    }

    /// The value a script's `return` gives.
    pub fn script(&mut self, js: &str) -> Value {
        self.cmd(
            "WebDriver:ExecuteScript",
            json!({ "script": js, "args": [] }),
        )["value"]
            .clone()
    }

    /// The page as a PNG.
    pub fn screenshot(&mut self) -> Vec<u8> {
        let r = self.cmd("WebDriver:TakeScreenshot", json!({}));
        base64::engine::general_purpose::STANDARD
            .decode(r["value"].as_str().unwrap())
            .unwrap()
    }
}

impl Drop for Firefox {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}
