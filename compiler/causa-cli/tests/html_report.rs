//! `causa simulate --html`: the self-contained report (summary, plotters
//! SVG plots, parameter table), its escaping of model text (an XSS corpus
//! in `test-fixtures/report/xss.mo`), and, with `CAUSA_MSL` set, a headless
//! Chromium screenshot of an MSL example's report kept under
//! `target/tmp/html-report/`. Also the JSON result payload the webview
//! renders (`webview/README.md`).
#![allow(
    clippy::disallowed_methods,
    reason = "the tests read the reports the binary wrote"
)]

use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn repo_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn out_dir() -> PathBuf {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("html-report");
    std::fs::create_dir_all(&dir).expect("create the output directory");
    dir
}

fn causa(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_causa"))
        .args(args)
        .current_dir(repo_root())
        .env_remove("MODELICAPATH")
        .output()
        .expect("causa runs")
}

/// Simulates `args` with `--html OUT` and returns the exit code and the HTML.
fn report(name: &str, args: &[&str]) -> (i32, String) {
    let path = out_dir().join(name);
    let _ = std::fs::remove_file(&path);
    let path_text = path.display().to_string();
    let mut all: Vec<&str> = vec!["simulate"];
    all.extend_from_slice(args);
    all.extend_from_slice(&["--html", &path_text, "-o", "/dev/null"]);
    let output = causa(&all);
    let code = output.status.code().expect("exit code");
    let html = std::fs::read_to_string(&path).unwrap_or_else(|e| {
        panic!(
            "{path_text} not written ({e}); stderr: {}",
            String::from_utf8_lossy(&output.stderr)
        )
    });
    (code, html)
}

/// The elements a report may contain; anything else (a `<script>`, an
/// `<img>` from model text) fails.
const ELEMENTS: &[&str] = &[
    "html",
    "head",
    "meta",
    "title",
    "style",
    "body",
    "header",
    "h1",
    "h2",
    "p",
    "section",
    "div",
    "table",
    "caption",
    "thead",
    "tbody",
    "tfoot",
    "tr",
    "th",
    "td",
    "code",
    "span",
    "strong",
    "br",
    "figure",
    "figcaption",
    // plotters' SVG backend
    "svg",
    "rect",
    "line",
    "polyline",
    "polygon",
    "path",
    "circle",
    "text",
];

/// Every tag is allowed, no attribute is an event handler, and nothing is
/// loaded from anywhere.
fn assert_safe_and_self_contained(html: &str) {
    let mut rest = html;
    while let Some(i) = rest.find('<') {
        rest = &rest[i + 1..];
        let tag_end = rest.find('>').expect("every tag is closed");
        let tag = &rest[..tag_end];
        if tag.starts_with('!') {
            continue; // <!DOCTYPE html>
        }
        let name: String = tag
            .trim_start_matches('/')
            .chars()
            .take_while(|c| c.is_ascii_alphanumeric())
            .collect();
        assert!(
            ELEMENTS.contains(&name.to_ascii_lowercase().as_str()),
            "unexpected element <{tag}>"
        );
        for attr in tag.split_whitespace().skip(1) {
            let attr = attr.to_ascii_lowercase();
            assert!(
                !attr.starts_with("on") && !attr.starts_with("href") && !attr.starts_with("src"),
                "unexpected attribute `{attr}` in <{tag}>"
            );
        }
    }
    // The SVG namespace is a name, not a resource.
    let text = html.replace("xmlns=\"http://www.w3.org/2000/svg\"", "");
    for needle in ["url(", "@import", "javascript:", "http://", "https://"] {
        assert!(!text.contains(needle), "the report refers to `{needle}`");
    }
    assert!(
        html.contains("content=\"default-src 'none'; style-src 'unsafe-inline'\""),
        "the report carries a strict Content-Security-Policy"
    );
}

fn count(html: &str, needle: &str) -> usize {
    html.matches(needle).count()
}

#[test]
fn bouncing_ball_report_has_summary_plots_and_parameters() {
    let (code, html) = report(
        "bouncing-ball.html",
        &["test-fixtures/sim/bouncing-ball.mo", "--stop", "2.5"],
    );
    assert_eq!(code, 0);
    assert!(html.starts_with("<!DOCTYPE html>"));
    assert_safe_and_self_contained(&html);
    assert!(html.contains("<h1>BouncingBall</h1>"));
    assert!(html.contains("Simulation succeeded"));
    // Summary: experiment, sizes, solver statistics and every phase.
    for needle in [
        "<th>stop</th><td class=\"num\">2.5</td>",
        "<th>states</th><td class=\"num\">2</td>",
        "<th>zero crossings</th><td class=\"num\">1</td>",
        "<th>method</th>",
        "<th>steps</th>",
        "<th>events</th>",
    ] {
        assert!(html.contains(needle), "missing `{needle}`");
    }
    for phase in ["parse", "flatten", "dae", "solve", "init", "simulate"] {
        assert!(
            html.contains(&format!("<tr><td>{phase}</td><td class=\"ok\">ok</td>")),
            "phase {phase}"
        );
    }
    // The two states are plotted, each as an SVG with a drawn line.
    assert_eq!(count(&html, "<svg "), 2);
    assert_eq!(count(&html, "<figure class=\"plot\""), 2);
    assert!(html.contains("<figcaption><code>h</code> <span class=\"desc\">height</span>"));
    assert!(html.contains("<figcaption><code>v</code> <span class=\"desc\">velocity</span>"));
    assert!(count(&html, "<polyline") >= 2);
    assert!(html.contains("time [s]"));
    // The parameter table.
    assert!(html.contains(
        "<tr><td><code>e</code></td><td class=\"num\">0.8</td><td></td><td>coefficient of restitution</td></tr>"
    ));
    assert!(html.contains(
        "<tr><td><code>g</code></td><td class=\"num\">9.81</td><td></td><td>gravity</td></tr>"
    ));
}

#[test]
fn plot_selects_signals_and_plot_all_plots_every_signal() {
    let (code, html) = report(
        "bouncing-ball-plot.html",
        &["test-fixtures/sim/bouncing-ball.mo", "--plot", "der(v),h"],
    );
    assert_eq!(code, 0);
    assert_eq!(count(&html, "<svg "), 2);
    let dv = html.find("<code>der(v)</code>").expect("der(v) plotted");
    let h = html.find("<code>h</code>").expect("h plotted");
    assert!(dv < h, "in the order asked for");
    assert!(html.contains("2 chosen signals"));

    let (code, html) = report(
        "bouncing-ball-all.html",
        &["test-fixtures/sim/bouncing-ball.mo", "--plot-all"],
    );
    assert_eq!(code, 0);
    // h, v, der(h), der(v); not the parameters e and g.
    assert_eq!(count(&html, "<svg "), 4);
    assert!(!html.contains("<figcaption><code>e</code>"));

    let out = causa(&[
        "simulate",
        "test-fixtures/sim/bouncing-ball.mo",
        "--html",
        "/dev/null",
        "--plot",
        "nosuch",
    ]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("no signal named `nosuch`"));
}

#[test]
fn model_text_is_escaped_everywhere() {
    let (code, html) = report("xss.html", &["test-fixtures/report/xss.mo"]);
    assert_eq!(code, 0);
    assert_safe_and_self_contained(&html);
    for raw in [
        "<script",
        "<img",
        "<b ",
        "<svg onload",
        "</figcaption><script",
    ] {
        assert!(!html.contains(raw), "unescaped `{raw}` in the report");
    }
    for escaped in [
        "<h1>&#39;&lt;img src=x onerror=alert(1)&gt;&#39;</h1>",
        "&lt;script&gt;alert(&#39;model&#39;)&lt;/script&gt;",
        "<code>&#39;&lt;svg onload=alert(3)&gt;&#39;</code>",
        "&lt;/figcaption&gt;&lt;script&gt;alert(4)&lt;/script&gt;",
        "<td>&lt;b onmouseover=alert(2)&gt;</td>",
        "&lt;script&gt;alert(&#39;k&#39;)&lt;/script&gt; &amp;",
    ] {
        assert!(html.contains(escaped), "missing `{escaped}`");
    }
    assert_eq!(count(&html, "<svg "), 1);
}

#[test]
fn a_failed_run_still_writes_the_report_with_the_error() {
    let (code, html) = report("broken.html", &["test-fixtures/report/broken.mo"]);
    assert_eq!(code, 1);
    assert_safe_and_self_contained(&html);
    assert!(html.contains("Simulation failed"));
    assert!(html.contains("<section id=\"error\">"));
    assert!(html.contains("in the flatten phase"));
    assert!(html.contains("broken.mo:5:"), "the error's location");
    assert_eq!(count(&html, "<svg "), 0);
}

#[test]
fn json_result_is_the_webview_payload() {
    let path = out_dir().join("bouncing-ball.json");
    let path_text = path.display().to_string();
    let out = causa(&[
        "simulate",
        "test-fixtures/sim/bouncing-ball.mo",
        "-o",
        &path_text,
    ]);
    assert_eq!(out.status.code(), Some(0));
    let v: Value =
        serde_json::from_str(&std::fs::read_to_string(&path).expect("written")).expect("JSON");
    assert_eq!(v["schema"], "causa-result/1");
    assert_eq!(v["model"], "BouncingBall");
    assert_eq!(v["experiment"]["stop"], 1.0);
    let time = v["time"].as_array().expect("time");
    let names: Vec<&str> = v["variables"]
        .as_array()
        .expect("variables")
        .iter()
        .map(|x| x["name"].as_str().expect("name"))
        .collect();
    // Every variable has a series as long as time, in the variables' order.
    let signals = v["signals"].as_object().expect("signals");
    assert_eq!(
        signals.keys().map(String::as_str).collect::<Vec<_>>().len(),
        names.len()
    );
    for name in &names {
        assert_eq!(signals[*name].as_array().expect("series").len(), time.len());
    }
    assert_eq!(v["variables"][0]["kind"], "state");
    assert_eq!(v["variables"][0]["description"], "height");
    assert_eq!(v["parameters"][0]["name"], "e");
    assert_eq!(v["parameters"][0]["value"], 0.8);
    assert!(!v["events"].as_array().expect("events").is_empty());
}

/// The report of an MSL example opens in Chromium with every plot laid out
/// on the page; the screenshot is kept as an artifact.
#[test]
fn msl_example_report_screenshot_in_headless_chromium() {
    let Some(msl) = std::env::var_os("CAUSA_MSL") else {
        eprintln!("skipped: CAUSA_MSL is not set");
        return;
    };
    let chromium = std::env::var_os("CHROMIUM").unwrap_or_else(|| "/usr/bin/chromium".into());
    if !Path::new(&chromium).exists() {
        eprintln!("skipped: no chromium at {}", Path::new(&chromium).display());
        return;
    }
    let msl = msl.to_string_lossy().into_owned();
    let (code, html) = report(
        "Damper.html",
        &[
            "--lib",
            &msl,
            "--model",
            "Modelica.Mechanics.Translational.Examples.Damper",
        ],
    );
    assert_eq!(code, 0);
    assert_safe_and_self_contained(&html);
    let plots = count(&html, "<svg ");
    assert!(plots >= 3, "the states are plotted: {plots}");
    let rows = count(&html, "<tr>");
    // Tall enough to hold the whole page (summary, plots, parameter table).
    let height = 900 + plots * 300 + rows * 30;
    let dir = out_dir();
    let png = dir.join("Damper.png");
    let _ = std::fs::remove_file(&png);
    let profile = dir.join("chromium-profile");
    let url = format!("file://{}", dir.join("Damper.html").display());
    let status = Command::new(&chromium)
        .args([
            "--headless",
            "--no-sandbox",
            "--disable-gpu",
            "--disable-quic",
            "--no-first-run",
            "--disable-background-networking",
            "--disable-component-update",
            "--disable-sync",
            "--disable-dev-shm-usage",
            "--hide-scrollbars",
        ])
        .arg(format!("--user-data-dir={}", profile.display()))
        .arg(format!("--window-size=1100,{height}"))
        .arg(format!("--screenshot={}", png.display()))
        .arg(&url)
        .output()
        .expect("chromium runs");
    assert!(
        status.status.success(),
        "chromium failed: {}",
        String::from_utf8_lossy(&status.stderr)
    );
    let bytes = std::fs::read(&png).expect("the screenshot is written");
    assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n");
    // IHDR: width and height, big-endian, at bytes 16..24.
    let w = u32::from_be_bytes(bytes[16..20].try_into().expect("4 bytes"));
    let h = u32::from_be_bytes(bytes[20..24].try_into().expect("4 bytes"));
    assert_eq!((w, h), (1100, u32::try_from(height).expect("fits")));
    // A page of text and six line plots compresses to far more than a blank one.
    assert!(bytes.len() > 100_000, "screenshot of {} bytes", bytes.len());
    eprintln!("screenshot: {} ({} plots, {w}x{h})", png.display(), plots);
}

#[test]
fn the_json_report_names_the_span_and_tolerance_used() {
    let dir = out_dir();
    let path = dir.join("bouncing-ball-report.json");
    let out = causa(&[
        "simulate",
        "test-fixtures/sim/bouncing-ball.mo",
        "--stop",
        "2.5",
        "--interval",
        "0.01",
        "--tolerance",
        "1e-7",
        "-o",
        dir.join("bouncing-ball-report.csv").to_str().unwrap(),
        "--report",
        path.to_str().unwrap(),
    ]);
    assert_eq!(out.status.code(), Some(0));
    let report: Value = serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap();
    assert_eq!(report["model"], "BouncingBall");
    assert_eq!(report["ok"], true);
    let e = &report["experiment"];
    assert_eq!(e["start"], 0.0);
    assert_eq!(e["stop"], 2.5);
    assert_eq!(e["interval"], 0.01);
    assert_eq!(e["tolerance"], 1e-7);
    assert!(report["solver"]["events"].as_u64().unwrap() > 0);
}
