//! The reproduction report: one self-contained `report.html` (inline CSS,
//! figures inlined as SVG text, no script, no external address) and the same
//! case tables as GitHub Markdown (for the README's section-3 tables).
//!
//! The page: title, when and how it was made and the total wall time, the
//! introduction, a summary (verdict counts and one row per case), then per
//! group its heading, text, figures and a table of its cases (name, the
//! paper's statement, the measured outcome, numbers, convergence, verdict
//! coloured, wall time) followed by the cases' own figures, then the notes.
//! All text is HTML-escaped.

use crate::diagnostics::classify::Verdict;
use crate::io::plots::{Plot, PlotError, to_svg};
use crate::io::{IoError, atomic_write};
use std::fmt::Write as _;
use std::path::Path;

/// The whole report.
#[derive(Debug, Clone)]
pub struct Report {
    /// Page title.
    pub title: String,
    /// When it was made (UTC, e.g. `2026-12-17 06:40:00 UTC`).
    pub generated_utc: String,
    /// The command line that made it.
    pub command: String,
    /// The machine it ran on (CPU, cores).
    pub machine: String,
    /// Wall time of the whole reproduction (s).
    pub total_wall_s: f64,
    /// Introduction paragraphs.
    pub intro: Vec<String>,
    /// The groups of cases (one per paper figure group).
    pub groups: Vec<ReportGroup>,
    /// Closing notes (one list item each).
    pub notes: Vec<String>,
}

/// A group of cases (e.g. section 3.1, centred cells).
#[derive(Debug, Clone)]
pub struct ReportGroup {
    /// Heading.
    pub title: String,
    /// Text under the heading (paragraphs separated by a blank line).
    pub text: String,
    /// The group's figures.
    pub figures: Vec<Figure>,
    /// Its cases.
    pub cases: Vec<ReportCase>,
}

/// A figure: caption and inline SVG.
#[derive(Debug, Clone)]
pub struct Figure {
    /// Caption (plain text).
    pub caption: String,
    /// The SVG document (`<svg ...>...</svg>`, an XML prolog is dropped).
    pub svg: String,
}

impl Figure {
    /// Render `plot` to SVG under `caption`.
    pub fn from_plot(caption: &str, plot: &impl Plot) -> Result<Self, PlotError> {
        Ok(Self {
            caption: caption.to_string(),
            svg: to_svg(plot)?,
        })
    }
}

/// One case's row.
#[derive(Debug, Clone)]
pub struct ReportCase {
    /// Case name.
    pub name: String,
    /// What the paper states for it.
    pub paper: String,
    /// The measured outcome.
    pub outcome: String,
    /// Measured numbers (name, value with unit).
    pub numbers: Vec<(String, String)>,
    /// Convergence statement (time-step levels).
    pub convergence: String,
    /// How the outcome compares with the paper.
    pub verdict: Verdict,
    /// Wall time of its runs (s).
    pub wall_s: f64,
    /// The case's own figures (drawn after the group's table).
    pub figures: Vec<Figure>,
}

/// Every verdict, in table order.
const VERDICTS: [Verdict; 5] = [
    Verdict::Agrees,
    Verdict::Partly,
    Verdict::Disagrees,
    Verdict::NotConverged,
    Verdict::NotRun,
];

/// Escape `&`, `<`, `>`, `"` and `'` for HTML text and attributes.
pub fn escape_html(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&#39;"),
            c => out.push(c),
        }
    }
    out
}

/// A wall time: `12.3 s`, `4 min 05 s`, `2 h 03 min`.
pub fn fmt_wall(s: f64) -> String {
    if !s.is_finite() || s < 0.0 {
        return "–".into();
    }
    if s < 60.0 {
        format!("{s:.1} s")
    } else if s < 3600.0 {
        let m = (s / 60.0).floor();
        format!("{m:.0} min {:02.0} s", (s - 60.0 * m).floor())
    } else {
        let h = (s / 3600.0).floor();
        format!("{h:.0} h {:02.0} min", ((s - 3600.0 * h) / 60.0).floor())
    }
}

fn verdict_class(v: Verdict) -> &'static str {
    match v {
        Verdict::Agrees => "v-agrees",
        Verdict::Partly => "v-partly",
        Verdict::Disagrees => "v-disagrees",
        Verdict::NotConverged => "v-notconv",
        Verdict::NotRun => "v-notrun",
    }
}

const CSS: &str = "body{font-family:'DejaVu Sans',Verdana,sans-serif;margin:0;background:#fff;color:#222}\
main{max-width:1180px;margin:0 auto;padding:16px 24px 48px}\
h1{font-size:1.7em;margin:.4em 0}h2{border-bottom:2px solid #ccd;padding-bottom:4px;margin-top:1.6em}\
.meta{color:#555;font-size:.92em}code{background:#f3f3f6;padding:1px 4px;border-radius:3px}\
table{border-collapse:collapse;margin:12px 0;font-size:.9em;width:100%}\
th,td{border:1px solid #ccd;padding:4px 7px;vertical-align:top;text-align:left}\
th{background:#eef0f6}td.num{text-align:right;white-space:nowrap}\
td ul{margin:0;padding-left:1.1em}\
.verdict{font-weight:bold;white-space:nowrap;border-radius:3px;padding:1px 6px}\
.v-agrees{background:#d4f4d4;color:#145214}.v-partly{background:#fff0c2;color:#6b4e00}\
.v-disagrees{background:#fbd3d0;color:#8a1c12}.v-notconv{background:#e4e0f0;color:#3d2e6b}.v-notrun{background:#eee;color:#555}\
figure{margin:16px 0;padding:8px;border:1px solid #e2e2ea;background:#fff}\
figure svg{max-width:100%;height:auto;display:block}\
figcaption{font-size:.9em;color:#444;margin-top:6px}\
.counts span{margin-right:14px}";

fn push_figure(out: &mut String, f: &Figure) {
    out.push_str("<figure>");
    let svg = f.svg.trim_start();
    let svg = match svg.strip_prefix("<?xml") {
        Some(rest) => rest.split_once("?>").map_or("", |(_, s)| s).trim_start(),
        None => svg,
    };
    if svg.starts_with("<svg") && !svg.to_ascii_lowercase().contains("<script") {
        out.push_str(svg);
    } else {
        out.push_str("<p>(figure not available)</p>");
    }
    let _ = writeln!(
        out,
        "<figcaption>{}</figcaption></figure>",
        escape_html(&f.caption)
    );
}

fn push_paragraphs(out: &mut String, text: &str) {
    for p in text.split("\n\n").map(str::trim).filter(|p| !p.is_empty()) {
        let _ = writeln!(out, "<p>{}</p>", escape_html(p));
    }
}

fn verdict_span(v: Verdict) -> String {
    format!(
        "<span class=\"verdict {}\">{}</span>",
        verdict_class(v),
        escape_html(v.label())
    )
}

fn anchor(g: usize, c: usize) -> String {
    format!("case-{}-{}", g + 1, c + 1)
}

/// The report as one HTML page.
pub fn render_html(r: &Report) -> String {
    let mut o = String::new();
    let _ = write!(
        o,
        "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n\
         <meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">\n\
         <title>{}</title>\n<style>{CSS}</style>\n</head>\n<body>\n<main>\n<h1>{}</h1>\n",
        escape_html(&r.title),
        escape_html(&r.title)
    );
    let _ = writeln!(
        o,
        "<p class=\"meta\">Generated {} on {} by <code>{}</code>; total wall time {}.</p>",
        escape_html(&r.generated_utc),
        escape_html(&r.machine),
        escape_html(&r.command),
        escape_html(&fmt_wall(r.total_wall_s))
    );
    for p in &r.intro {
        push_paragraphs(&mut o, p);
    }
    // Summary.
    let all: Vec<(usize, usize, &ReportCase)> = r
        .groups
        .iter()
        .enumerate()
        .flat_map(|(g, grp)| grp.cases.iter().enumerate().map(move |(c, k)| (g, c, k)))
        .collect();
    o.push_str("<section id=\"summary\">\n<h2>Summary</h2>\n<p class=\"counts\">");
    let _ = write!(o, "<span>{} cases:</span>", all.len());
    for v in VERDICTS {
        let n = all.iter().filter(|(_, _, c)| c.verdict == v).count();
        let _ = write!(o, "<span>{} {n}</span>", verdict_span(v));
    }
    let _ = writeln!(
        o,
        "<span>total wall time {}</span></p>",
        escape_html(&fmt_wall(r.total_wall_s))
    );
    o.push_str(
        "<table>\n<thead><tr><th>Group</th><th>Case</th><th>Verdict</th><th>Wall time</th></tr></thead>\n<tbody>\n",
    );
    for &(g, c, case) in &all {
        let _ = writeln!(
            o,
            "<tr><td>{}</td><td><a href=\"#{}\">{}</a></td><td>{}</td><td class=\"num\">{}</td></tr>",
            escape_html(&r.groups[g].title),
            anchor(g, c),
            escape_html(&case.name),
            verdict_span(case.verdict),
            escape_html(&fmt_wall(case.wall_s))
        );
    }
    o.push_str("</tbody>\n</table>\n</section>\n");
    // Groups.
    for (g, grp) in r.groups.iter().enumerate() {
        let _ = writeln!(
            o,
            "<section id=\"group-{}\">\n<h2>{}</h2>",
            g + 1,
            escape_html(&grp.title)
        );
        push_paragraphs(&mut o, &grp.text);
        for f in &grp.figures {
            push_figure(&mut o, f);
        }
        if !grp.cases.is_empty() {
            o.push_str(
                "<table>\n<thead><tr><th>Case</th><th>Paper</th><th>Measured</th><th>Numbers</th>\
                 <th>Convergence</th><th>Verdict</th><th>Wall time</th></tr></thead>\n<tbody>\n",
            );
            for (c, case) in grp.cases.iter().enumerate() {
                let numbers: String = case
                    .numbers
                    .iter()
                    .map(|(k, v)| format!("<li>{}: {}</li>", escape_html(k), escape_html(v)))
                    .collect();
                let _ = writeln!(
                    o,
                    "<tr id=\"{}\"><td>{}</td><td>{}</td><td>{}</td><td><ul>{numbers}</ul></td>\
                     <td>{}</td><td>{}</td><td class=\"num\">{}</td></tr>",
                    anchor(g, c),
                    escape_html(&case.name),
                    escape_html(&case.paper),
                    escape_html(&case.outcome),
                    escape_html(&case.convergence),
                    verdict_span(case.verdict),
                    escape_html(&fmt_wall(case.wall_s))
                );
            }
            o.push_str("</tbody>\n</table>\n");
        }
        for case in grp.cases.iter().filter(|c| !c.figures.is_empty()) {
            let _ = writeln!(o, "<h3>{}</h3>", escape_html(&case.name));
            for f in &case.figures {
                push_figure(&mut o, f);
            }
        }
        o.push_str("</section>\n");
    }
    if !r.notes.is_empty() {
        o.push_str("<section id=\"notes\">\n<h2>Notes</h2>\n<ul>\n");
        for n in &r.notes {
            let _ = writeln!(o, "<li>{}</li>", escape_html(n));
        }
        o.push_str("</ul>\n</section>\n");
    }
    o.push_str("</main>\n</body>\n</html>\n");
    o
}

/// Write [`render_html`] of `r` to `path` atomically.
pub fn write_report(path: &Path, r: &Report) -> Result<(), IoError> {
    atomic_write(path, render_html(r).as_bytes())
}

/// Escape text for a Markdown table cell (`|`, newlines, and HTML's `<`, `&`).
fn md_cell(s: &str) -> String {
    s.trim()
        .replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('|', "\\|")
        .replace("\r\n", "<br>")
        .replace('\n', "<br>")
}

/// The groups' case tables as GitHub Markdown: per group a `###` heading and
/// a table (case, paper, measured, numbers, convergence, verdict, wall
/// time), then a line of the verdict counts.
pub fn markdown_tables(r: &Report) -> String {
    let mut o = String::new();
    for grp in r.groups.iter().filter(|g| !g.cases.is_empty()) {
        let _ = writeln!(o, "### {}\n", md_cell(&grp.title));
        o.push_str("| Case | Paper | Measured | Numbers | Convergence | Verdict | Wall time |\n");
        o.push_str("|---|---|---|---|---|---|---:|\n");
        for c in &grp.cases {
            let numbers = c
                .numbers
                .iter()
                .map(|(k, v)| format!("{}: {}", md_cell(k), md_cell(v)))
                .collect::<Vec<_>>()
                .join("<br>");
            let _ = writeln!(
                o,
                "| {} | {} | {} | {} | {} | **{}** | {} |",
                md_cell(&c.name),
                md_cell(&c.paper),
                md_cell(&c.outcome),
                numbers,
                md_cell(&c.convergence),
                c.verdict.label(),
                fmt_wall(c.wall_s)
            );
        }
        o.push('\n');
    }
    let cases: Vec<&ReportCase> = r.groups.iter().flat_map(|g| &g.cases).collect();
    let counts: Vec<String> = VERDICTS
        .iter()
        .map(|&v| {
            let n = cases.iter().filter(|c| c.verdict == v).count();
            format!("{} {n}", v.label())
        })
        .collect();
    let _ = writeln!(
        o,
        "{} cases: {}; total wall time {}.",
        cases.len(),
        counts.join(", "),
        fmt_wall(r.total_wall_s)
    );
    o
}

#[cfg(test)]
mod tests {
    use super::*;

    fn case(name: &str, v: Verdict) -> ReportCase {
        ReportCase {
            name: name.into(),
            paper: "parachute | centred".into(),
            outcome: "slipper <b>".into(),
            numbers: vec![("y_end".into(), "5.01 µm".into())],
            convergence: "dt/2: 0.3 %".into(),
            verdict: v,
            wall_s: 125.0,
            figures: vec![Figure {
                caption: "fig & more".into(),
                svg: "<?xml version=\"1.0\"?>\n<svg width=\"10\" height=\"10\"></svg>".into(),
            }],
        }
    }

    fn report() -> Report {
        Report {
            title: "Shi <et al.>".into(),
            generated_utc: "2026-12-17 06:40 UTC".into(),
            command: "rbcflow reproduce --out x".into(),
            machine: "2 cores".into(),
            total_wall_s: 3725.0,
            intro: vec!["first\n\nsecond".into()],
            groups: vec![ReportGroup {
                title: "3.1 centred".into(),
                text: "text".into(),
                figures: vec![Figure {
                    caption: "bad".into(),
                    svg: "<script>alert(1)</script>".into(),
                }],
                cases: vec![case("a", Verdict::Agrees), case("b", Verdict::NotConverged)],
            }],
            notes: vec!["n1".into()],
        }
    }

    #[test]
    fn html_is_escaped_and_complete() {
        let h = render_html(&report());
        assert!(h.starts_with("<!DOCTYPE html>"));
        assert!(h.contains("Shi &lt;et al.&gt;"));
        assert!(h.contains("slipper &lt;b&gt;"));
        assert!(!h.contains("<script"));
        assert!(h.contains("(figure not available)"));
        assert_eq!(h.matches("<svg").count(), 2);
        assert!(!h.contains("<?xml"));
        assert!(h.contains("v-agrees") && h.contains("v-notconv"));
        assert!(h.contains("1 h 02 min") && h.contains("2 min 05 s"));
        assert!(!h.contains("http://") && !h.contains("https://"));
        assert_eq!(h.matches("<p>first</p>").count(), 1);
        assert!(h.contains("href=\"#case-1-2\"") && h.contains("id=\"case-1-2\""));
    }

    #[test]
    fn markdown_tables_escape_pipes() {
        let m = markdown_tables(&report());
        assert!(m.contains("### 3.1 centred"));
        assert!(m.contains("parachute \\| centred"));
        assert!(m.contains("**not converged**"));
        assert!(m.contains("2 cases: agrees 1, partly 0, disagrees 0, not converged 1"));
        let rows = m
            .lines()
            .filter(|l| l.starts_with("| a ") || l.starts_with("| b "))
            .count();
        assert_eq!(rows, 2);
    }

    #[test]
    fn wall_times() {
        assert_eq!(fmt_wall(12.34), "12.3 s");
        assert_eq!(fmt_wall(f64::NAN), "–");
        assert_eq!(fmt_wall(7200.0), "2 h 00 min");
    }
}
