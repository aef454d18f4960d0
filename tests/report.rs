//! The HTML report opened in a real browser: a small report built from run
//! folders in `docs/runs` (two cases, histories and snapshot strips) is
//! written to a temporary folder and loaded by headless Chromium, which must
//! log no console message (the page has no script: any message, an uncaught
//! error or a failed load, is a fault), whose DOM must hold the figures and
//! tables, and whose screenshot must not be blank. Two deliberately broken
//! pages (a script error, an empty page) prove the checks can fail.
//!
//! Needs Debian's `chromium` (CI installs it); without it the tests fail,
//! unless `RBCFLOW_SKIP_BROWSER=1`, which skips the browser checks.

use rbcflow::diagnostics::classify::Verdict;
use rbcflow::io::plots::histories::{HistoryCase, Quantity, history_figure};
use rbcflow::io::plots::snapshots::{SnapshotRow, SnapshotStrip, Times};
use rbcflow::io::plots::{Format, write_plot};
use rbcflow::io::report::{
    Figure, Report, ReportCase, ReportGroup, markdown_tables, render_html, write_report,
};
use rbcflow::io::run_data::read_run;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

const RUNS: [&str; 2] = ["r4-rbc-center-s0.481-kb10", "r4-rbc-offcenter-s0.9-kb100"];

fn runs_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("docs/runs")
}

/// A report of two real cases with a history figure, a snapshot strip and
/// a per-case figure; also writes the figures' PNGs into `dir`.
fn small_report(dir: &Path) -> Report {
    let runs: Vec<_> = RUNS
        .iter()
        .map(|r| read_run(&runs_dir().join(r)).expect("read docs/runs"))
        .collect();
    let cases: Vec<HistoryCase> = runs
        .iter()
        .map(|r| HistoryCase {
            label: &r.case,
            series: &r.bodies[0],
        })
        .collect();
    let hist = history_figure(
        "Height and inclination",
        &cases,
        &[Quantity::Height, Quantity::Angle],
        None,
    );
    let rows: Vec<SnapshotRow> = runs
        .iter()
        .map(|r| {
            SnapshotRow::from_series(
                &r.case,
                &r.bodies[0],
                r.channel_height_um(),
                &Times::Even(6),
            )
        })
        .collect();
    let snaps = SnapshotStrip::new("Outlines", rows);
    write_plot(&hist, &dir.join("histories"), &[Format::Png, Format::Svg]).unwrap();
    write_plot(&snaps, &dir.join("snapshots"), &[Format::Png, Format::Svg]).unwrap();
    let omega = history_figure(
        "Angular velocity, 0-20 ms",
        &cases[..1],
        &[Quantity::AngularVelocity],
        Some((0.0, 20.0)),
    );
    let case = |k: usize, verdict| ReportCase {
        name: runs[k].case.clone(),
        paper: "oscillates, then settles at a fixed angle <& stays centred>".into(),
        outcome: format!(
            "y at the end {:.3} µm",
            runs[k].bodies[0].y_um.last().unwrap()
        ),
        numbers: vec![("end (ms)".into(), format!("{}", runs[k].bodies[0].end_ms()))],
        convergence: "dt/2: within 1 %".into(),
        verdict,
        wall_s: 600.0 + k as f64,
        figures: if k == 0 {
            vec![Figure::from_plot("ω, first 20 ms", &omega).unwrap()]
        } else {
            Vec::new()
        },
    };
    Report {
        title: "rbcflow: test report".into(),
        generated_utc: "2026-12-17 06:00:00 UTC".into(),
        command: "cargo test --test report".into(),
        machine: "test".into(),
        total_wall_s: 1201.0,
        intro: vec!["A two-case report made by tests/report.rs.".into()],
        groups: vec![ReportGroup {
            title: "Section 3.1: cells".into(),
            text: "Centred and off-centre cells.".into(),
            figures: vec![
                Figure::from_plot("Height and inclination against time", &hist).unwrap(),
                Figure::from_plot("Outlines at six times", &snaps).unwrap(),
            ],
            cases: vec![case(0, Verdict::Agrees), case(1, Verdict::Partly)],
        }],
        notes: vec!["Test only.".into()],
    }
}

/// What the browser made of a page.
struct Rendered {
    /// Console lines (`CONSOLE` in Chromium's log).
    console: Vec<String>,
    /// The DOM after loading.
    dom: String,
    /// The screenshot.
    image: image::RgbImage,
}

fn find_browser() -> Option<PathBuf> {
    let path = std::env::var_os("PATH")?;
    ["chromium", "chromium-browser", "google-chrome"]
        .iter()
        .flat_map(|n| std::env::split_paths(&path).map(move |d| d.join(n)))
        .find(|p| p.is_file())
}

/// The browser, or `None` when it is missing and `RBCFLOW_SKIP_BROWSER=1`.
fn browser() -> Option<PathBuf> {
    match find_browser() {
        Some(b) => Some(b),
        None if std::env::var("RBCFLOW_SKIP_BROWSER").as_deref() == Ok("1") => {
            eprintln!("RBCFLOW_SKIP_BROWSER=1: browser checks skipped");
            None
        }
        None => panic!(
            "headless Chromium is needed to check report.html: install it \
             (`apt-get install -y chromium`), or set RBCFLOW_SKIP_BROWSER=1 to skip"
        ),
    }
}

fn run_browser(browser: &Path, args: &[String], work: &Path) -> (String, String) {
    let mut child = Command::new(browser)
        .args([
            "--headless=new",
            "--no-sandbox",
            "--disable-gpu",
            "--no-first-run",
            "--hide-scrollbars",
            "--enable-logging=stderr",
            "--v=0",
        ])
        .arg(format!(
            "--user-data-dir={}",
            work.join("profile").display()
        ))
        .args(args)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("start the browser");
    let (mut out, mut err) = (child.stdout.take().unwrap(), child.stderr.take().unwrap());
    let t_out = std::thread::spawn(move || {
        let mut s = String::new();
        std::io::Read::read_to_string(&mut out, &mut s).ok();
        s
    });
    let t_err = std::thread::spawn(move || {
        let mut s = String::new();
        std::io::Read::read_to_string(&mut err, &mut s).ok();
        s
    });
    let start = Instant::now();
    loop {
        if child.try_wait().expect("wait for the browser").is_some() {
            break;
        }
        if start.elapsed() > Duration::from_secs(120) {
            child.kill().ok();
            child.wait().ok();
            panic!("the browser did not finish in 120 s");
        }
        std::thread::sleep(Duration::from_millis(100));
    }
    (t_out.join().unwrap(), t_err.join().unwrap())
}

/// Load `page` in headless Chromium: console lines, DOM, screenshot.
fn render(browser: &Path, page: &Path, work: &Path) -> Rendered {
    let url = format!("file://{}", page.canonicalize().unwrap().display());
    let shot = work.join("shot.png");
    let (_, err) = run_browser(
        browser,
        &[
            format!("--screenshot={}", shot.display()),
            "--window-size=1200,2000".into(),
            url.clone(),
        ],
        work,
    );
    let console = err
        .lines()
        .filter(|l| l.contains(":CONSOLE"))
        .map(str::to_string)
        .collect();
    let (dom, _) = run_browser(browser, &["--dump-dom".into(), url], work);
    let image = image::open(&shot)
        .unwrap_or_else(|e| panic!("no screenshot {}: {e}\n{err}", shot.display()))
        .to_rgb8();
    Rendered {
        console,
        dom,
        image,
    }
}

/// Fraction of pixels that are not white, and the number of distinct colours.
fn ink(img: &image::RgbImage) -> (f64, usize) {
    let mut colours = std::collections::HashSet::new();
    let mut dark = 0usize;
    for p in img.pixels() {
        if p.0.iter().any(|&c| c < 240) {
            dark += 1;
        }
        if colours.len() < 100_000 {
            colours.insert(p.0);
        }
    }
    (
        dark as f64 / (img.width() * img.height()).max(1) as f64,
        colours.len(),
    )
}

/// The checks a rendered report must pass; `Err` says which failed.
fn assess(r: &Rendered, min_svgs: usize) -> Result<(), String> {
    if !r.console.is_empty() {
        return Err(format!("console messages:\n{}", r.console.join("\n")));
    }
    let svgs = r.dom.matches("<svg").count();
    if svgs < min_svgs {
        return Err(format!("the DOM holds {svgs} <svg>, expected {min_svgs}"));
    }
    let (frac, colours) = ink(&r.image);
    if frac < 0.02 || colours < 16 {
        return Err(format!(
            "the screenshot looks blank: {:.4} of pixels not white, {colours} colours",
            frac
        ));
    }
    Ok(())
}

#[test]
fn report_renders_in_chromium() {
    let dir = tempfile::tempdir().unwrap();
    let r = small_report(dir.path());
    let page = dir.path().join("report.html");
    write_report(&page, &r).unwrap();
    let html = std::fs::read_to_string(&page).unwrap();
    assert_eq!(html, render_html(&r));
    assert_eq!(html.matches("<svg").count(), 3);
    // No external address (the SVG namespace names are not loaded) and no script.
    let bare = html.replace("http://www.w3.org/", "");
    assert!(!bare.contains("http://") && !bare.contains("https://") && !html.contains("<script"));
    assert!(html.contains("&lt;&amp; stays centred&gt;"));
    let md = markdown_tables(&r);
    assert!(md.contains("| rbc-center-s0.481-kb10 |") && md.contains("**partly**"));
    for f in [
        "histories.png",
        "snapshots.png",
        "histories.svg",
        "snapshots.svg",
    ] {
        assert!(dir.path().join(f).is_file(), "{f}");
    }
    let png = image::open(dir.path().join("snapshots.png")).unwrap();
    assert_eq!(png.width(), 1100);
    if let Ok(keep) = std::env::var("RBCFLOW_REPORT_KEEP") {
        let keep = Path::new(&keep);
        std::fs::create_dir_all(keep).unwrap();
        for f in ["report.html", "histories.png", "snapshots.png"] {
            std::fs::copy(dir.path().join(f), keep.join(f)).unwrap();
        }
    }
    let Some(b) = browser() else { return };
    let rendered = render(&b, &page, dir.path());
    if let Ok(keep) = std::env::var("RBCFLOW_REPORT_KEEP") {
        rendered
            .image
            .save(Path::new(&keep).join("screenshot.png"))
            .unwrap();
    }
    assess(&rendered, 3).unwrap();
    assert!(rendered.dom.contains("v-agrees") && rendered.dom.contains("v-partly"));
    assert!(rendered.dom.contains("rbc-offcenter-s0.9-kb100"));
}

#[test]
fn checker_detects_a_script_error() {
    let Some(b) = browser() else { return };
    let dir = tempfile::tempdir().unwrap();
    let page = dir.path().join("broken.html");
    // A page that would pass the other checks, but for its script error.
    let svg = "<svg width=\"800\" height=\"600\"><rect width=\"800\" height=\"600\" fill=\"#36c\"/>\
               <circle cx=\"300\" cy=\"300\" r=\"200\" fill=\"#c33\"/></svg>";
    let html = format!(
        "<!DOCTYPE html><html><body><h1>broken</h1>{svg}{svg}{svg}\
         <script>no_such_function();</script></body></html>"
    );
    std::fs::write(&page, html).unwrap();
    let r = render(&b, &page, dir.path());
    let err = assess(&r, 3).expect_err("a script error must fail the check");
    assert!(err.contains("no_such_function"), "{err}");
}

#[test]
fn checker_detects_a_blank_page() {
    let Some(b) = browser() else { return };
    let dir = tempfile::tempdir().unwrap();
    let page = dir.path().join("blank.html");
    std::fs::write(
        &page,
        "<!DOCTYPE html><html><body><svg width=\"1\" height=\"1\"></svg>\
         <svg width=\"1\" height=\"1\"></svg><svg width=\"1\" height=\"1\"></svg></body></html>",
    )
    .unwrap();
    let r = render(&b, &page, dir.path());
    let err = assess(&r, 3).expect_err("a blank page must fail the check");
    assert!(err.contains("blank"), "{err}");
}
