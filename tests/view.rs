//! `cavsim run --view` / `cavsim view`: the page opens from a file URL in
//! headless Chromium and headless Firefox, plays, draws every vehicle,
//! raises no JavaScript error, and a screenshot is taken. A page whose
//! script fails is caught. Chromium and Firefox (Debian's `chromium` and
//! `firefox-esr`, installed by .ci/run) must be present: the tests fail
//! without them unless CAVSIM_SKIP_BROWSER=1.

mod marionette;

use std::path::{Path, PathBuf};
use std::process::Command;

/// The browser named by `$var` or found on PATH under one of `names`.
fn browser(var: &str, names: &[&str], debian: &str) -> Option<PathBuf> {
    if std::env::var("CAVSIM_SKIP_BROWSER").as_deref() == Ok("1") {
        eprintln!("CAVSIM_SKIP_BROWSER=1: skipping the browser test");
        return None;
    }
    if let Some(p) = std::env::var_os(var).filter(|s| !s.is_empty()) {
        return Some(PathBuf::from(p));
    }
    for name in names {
        for dir in std::env::split_paths(&std::env::var_os("PATH").unwrap_or_default()) {
            let p = dir.join(name);
            if p.is_file() {
                return Some(p);
            }
        }
    }
    panic!(
        "this test needs {} (Debian: apt-get install {debian}; or set ${var}); \
         set CAVSIM_SKIP_BROWSER=1 to skip it",
        names[0]
    );
}

fn chromium() -> Option<PathBuf> {
    browser(
        "CHROMIUM",
        &["chromium", "chromium-browser", "google-chrome"],
        "chromium",
    )
}

/// A PNG of a drawn page, not of a blank one.
fn assert_screenshot(png: &[u8]) {
    assert!(
        png.starts_with(b"\x89PNG") && png.len() > 20_000,
        "{} bytes",
        png.len()
    );
}

/// The page with its embedded data corrupted, so that its script fails.
fn broken_page(dir: &Path, text: &str) -> PathBuf {
    let broken = dir.join("broken.html");
    std::fs::write(&broken, text.replacen("\"x\":\"", "\"x\":\"%%", 1)).unwrap();
    broken
}

/// The Sugiyama ring run with `--view` into `dir/run`: its page and text.
fn viewed_run(dir: &Path) -> (PathBuf, String) {
    let sc = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios/sugiyama_ring.toml");
    let run = dir.join("run");
    let o = Command::new(env!("CARGO_BIN_EXE_cavsim"))
        .arg("run")
        .arg(&sc)
        .arg("--out")
        .arg(&run)
        .arg("--view")
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let page = run.join("view.html");
    let text = std::fs::read_to_string(&page).unwrap();
    (page, text)
}

/// The page's status attributes after `ms` of virtual time.
fn status(browser: &Path, page: &Path, ms: u32) -> std::collections::HashMap<String, String> {
    let url = format!("file://{}", page.display());
    let o = Command::new(browser)
        .args(["--headless", "--no-sandbox", "--disable-gpu"])
        .arg(format!("--virtual-time-budget={ms}"))
        .arg("--dump-dom")
        .arg(&url)
        .output()
        .unwrap();
    let dom = String::from_utf8_lossy(&o.stdout).into_owned();
    let at = dom
        .find("<div id=\"status\"")
        .unwrap_or_else(|| panic!("no status in\n{dom}"));
    let tag = &dom[at..at + dom[at..].find('>').unwrap()];
    tag.split(" data-")
        .skip(1)
        .filter_map(|kv| {
            let (k, v) = kv.split_once('=')?;
            Some((k.to_string(), v.trim_matches('"').to_string()))
        })
        .collect()
}

#[test]
fn the_viewer_plays_in_a_real_browser() {
    let Some(browser) = chromium() else {
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let (page, text) = viewed_run(dir.path());
    assert!(
        !text.contains("http://") && !text.contains("https://"),
        "no network"
    );

    let s = status(&browser, &page, 3000);
    assert_eq!(s["errors"], "0", "JavaScript error: {}", s["error"]);
    assert_eq!(s["vehicles"], "22", "{s:?}");
    assert!(s["frames"].parse::<u32>().unwrap() >= 10, "it plays: {s:?}");
    assert!(
        s["painted"].parse::<u32>().unwrap() > 22 * 20,
        "vehicles drawn: {s:?}"
    );

    let shot = dir.path().join("view.png");
    let o = Command::new(&browser)
        .args([
            "--headless",
            "--no-sandbox",
            "--disable-gpu",
            "--window-size=1300,1000",
        ])
        .arg("--virtual-time-budget=2000")
        .arg(format!("--screenshot={}", shot.display()))
        .arg(format!("file://{}", page.display()))
        .output()
        .unwrap();
    assert!(o.status.success());
    assert_screenshot(&std::fs::read(&shot).unwrap());

    // the harness sees a failing script
    let s = status(&browser, &broken_page(dir.path(), &text), 1000);
    assert_ne!(s["errors"], "0", "{s:?}");
    assert_eq!(s["frames"], "0");
}

#[test]
fn the_viewer_plays_in_firefox() {
    let Some(firefox) = browser("FIREFOX", &["firefox-esr", "firefox"], "firefox-esr") else {
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let (page, text) = viewed_run(dir.path());
    let mut ff = marionette::Firefox::start(&firefox, &dir.path().join("profile"));
    ff.open(&format!("file://{}", page.display()));
    // real time: Firefox has no virtual clock; the page asks for 30+ frames/s
    std::thread::sleep(std::time::Duration::from_secs(3));
    let s = ff.script("return Object.assign({}, document.getElementById('status').dataset);");
    let get = |k: &str| {
        s[k].as_str()
            .unwrap_or_else(|| panic!("no {k} in {s}"))
            .to_string()
    };
    assert_eq!(get("errors"), "0", "JavaScript error: {}", get("error"));
    assert_eq!(get("vehicles"), "22", "{s}");
    assert!(get("frames").parse::<u32>().unwrap() >= 10, "it plays: {s}");
    assert!(
        get("painted").parse::<u32>().unwrap() > 22 * 10,
        "vehicles drawn: {s}"
    );
    assert_screenshot(&ff.screenshot());
    // a failing script is seen here too
    ff.open(&format!(
        "file://{}",
        broken_page(dir.path(), &text).display()
    ));
    std::thread::sleep(std::time::Duration::from_secs(1));
    let s = ff.script("return Object.assign({}, document.getElementById('status').dataset);");
    assert_ne!(s["errors"], "0", "{s}");
    assert_eq!(s["frames"], "0", "{s}");
}
