//! Fig. 5: the histogram of the path-length error `(L - L*) / L*` over successful episodes,
//! one panel per agent on the same x axis, the median marked. Each bin can link to the list
//! of its episodes ([`bin_members`], written as `fig5-bins.html` by `figures::bins_page`).

use templar_nav::eval::{EpisodeResult, OPTIMAL, Summary};

use super::svg::{Anchor, Style, Svg};

const WIDTH: f32 = 720.0;
const PANEL: f32 = 120.0;
const TOP: f32 = 56.0;
const LEFT: f32 = 170.0;
const RIGHT: f32 = 24.0;
const BOTTOM: f32 = 44.0;
/// Bins across the shared axis.
pub const BINS: usize = 25;

/// The shared x range: from 0 to the largest 0.95 quantile of any row (at least 0.1), so one
/// outlier does not squash every panel; larger errors fall in the last bin.
fn x_max(rows: &[(String, Vec<f64>)]) -> f64 {
    rows.iter()
        .filter_map(|(_, e)| templar_nav::eval::metrics::quantile(e, 0.95))
        .fold(0.1, f64::max)
}

/// The path errors of every row but the reference, in the summary's order.
pub fn path_errors<'a>(
    summary: &'a Summary,
    episodes: &[EpisodeResult],
) -> Vec<(&'a str, Vec<f64>)> {
    summary
        .agent_order
        .iter()
        .filter(|name| name.as_str() != OPTIMAL)
        .map(|name| {
            let errors = episodes
                .iter()
                .filter(|e| &e.agent == name)
                .filter_map(|e| e.path_error.map(f64::from))
                .collect();
            (name.as_str(), errors)
        })
        .collect()
}

/// Counts per bin of `[0, max)`; values beyond go to the last bin, negative ones (noise can
/// make `L` a hair shorter than `L*`) to the first.
pub fn bin_counts(values: &[f64], max: f64, bins: usize) -> Vec<usize> {
    let mut counts = vec![0; bins];
    if bins == 0 || max <= 0.0 {
        return counts;
    }
    for &v in values {
        counts[bin_of(v, max, bins)] += 1;
    }
    counts
}

/// The bin of `v` (`bins > 0`, `max > 0`), as [`bin_counts`] counts it.
fn bin_of(v: f64, max: f64, bins: usize) -> usize {
    // A value on a decimal bin edge (0.15 of 0.2 in 4 bins) may land a rounding error below
    // it; the small nudge puts it in the bin it starts, as a reader expects.
    let b = (v / max * bins as f64 + 1e-9).floor();
    if b.is_finite() {
        b.clamp(0.0, (bins - 1) as f64) as usize
    } else {
        bins - 1
    }
}

/// The episodes in each bin of Fig. 5, per agent row (the rows and bins of
/// [`draw_histogram`]): `(agent, per bin the successful episodes in it, in episode order)`.
pub fn bin_members<'a>(
    summary: &'a Summary,
    episodes: &'a [EpisodeResult],
) -> Vec<(&'a str, Vec<Vec<&'a EpisodeResult>>)> {
    let rows: Vec<(String, Vec<f64>)> = path_errors(summary, episodes)
        .into_iter()
        .map(|(name, errors)| (name.to_owned(), errors))
        .collect();
    let max = x_max(&rows);
    summary
        .agent_order
        .iter()
        .filter(|name| name.as_str() != OPTIMAL)
        .map(|name| {
            let mut bins = vec![Vec::new(); BINS];
            for e in episodes.iter().filter(|e| &e.agent == name) {
                if let Some(error) = e.path_error {
                    bins[bin_of(f64::from(error), max, BINS)].push(e);
                }
            }
            (name.as_str(), bins)
        })
        .collect()
}

/// The anchor of bin `bin` of `agent`'s row on the bins page.
pub fn bin_anchor(agent: &str, bin: usize) -> String {
    format!("{agent}-{bin:02}")
}

/// The page Fig. 5's bins link to (next to the figure and report.html).
pub const BINS_PAGE: &str = "fig5-bins.html";

/// Draws Fig. 5 for the rows of `summary`.
pub fn draw_histogram(summary: &Summary, episodes: &[EpisodeResult]) -> Svg {
    let rows: Vec<(String, Vec<f64>)> = path_errors(summary, episodes)
        .into_iter()
        .map(|(name, errors)| {
            let privileged = summary.agents.get(name).is_some_and(|a| a.privileged);
            let label = if privileged {
                format!("{name} *")
            } else {
                name.to_owned()
            };
            (label, errors)
        })
        .collect();
    let footnote =
        (!summary.agent_order.is_empty()).then_some("* privileged: sees the true obstacle states");
    let anchors: Vec<String> = path_errors(summary, episodes)
        .into_iter()
        .map(|(name, _)| name.to_owned())
        .collect();
    draw_rows(summary.test_worlds, &rows, footnote, Some(&anchors))
}

/// Draws Fig. 5 from labelled rows of path errors in `test_worlds` worlds, with an optional
/// footnote: the figure of any domain's evaluation.
pub fn draw_error_rows(
    test_worlds: usize,
    rows: &[(String, Vec<f64>)],
    footnote: Option<&str>,
) -> Svg {
    draw_rows(test_worlds, rows, footnote, None)
}

/// [`draw_error_rows`], each non-empty bin linked to [`BINS_PAGE`]`#`[`bin_anchor`] of its
/// row's name in `anchors`, when given.
fn draw_rows(
    test_worlds: usize,
    rows: &[(String, Vec<f64>)],
    footnote: Option<&str>,
    anchors: Option<&[String]>,
) -> Svg {
    let height = TOP + PANEL * rows.len().max(1) as f32 + BOTTOM;
    let mut svg = Svg::new(WIDTH, height);
    svg.text(
        WIDTH / 2.0,
        22.0,
        15.0,
        Anchor::Middle,
        "black",
        &format!(
            "Fig. 5: path length error (L - L*) / L* over successful episodes, {test_worlds} test worlds"
        ),
    );
    svg.text(
        WIDTH / 2.0,
        40.0,
        11.0,
        Anchor::Middle,
        "#555",
        "red line: median; the last bin holds everything beyond the axis",
    );
    let max = x_max(rows);
    let plot_w = WIDTH - LEFT - RIGHT;
    let x_of = |v: f64| LEFT + (v / max).clamp(0.0, 1.0) as f32 * plot_w;
    let bar = Style::fill("#4c72b0").with_stroke("white", 0.5);
    for (i, (label, errors)) in rows.iter().enumerate() {
        let top = TOP + PANEL * i as f32;
        let base = top + PANEL - 18.0;
        let counts = bin_counts(errors, max, BINS);
        let peak = counts.iter().copied().max().unwrap_or(0).max(1) as f32;
        let bin_w = plot_w / BINS as f32;
        for (b, &c) in counts.iter().enumerate() {
            let h = (PANEL - 30.0) * c as f32 / peak;
            let x = LEFT + bin_w * b as f32;
            match anchors.map(|a| &a[i]) {
                Some(anchor) if c > 0 => {
                    let href = format!("{BINS_PAGE}#{}", bin_anchor(anchor, b));
                    let title = format!("{c} episodes: list and viewers");
                    svg.link(&href, &title, |svg| {
                        // The whole column is the target: a one-episode bar is a sliver.
                        svg.rect(
                            x,
                            top + 6.0,
                            bin_w,
                            base - top - 6.0,
                            &Style::fill("white").with_fill_opacity(0.0),
                        );
                        svg.rect(x, base - h, bin_w, h, &bar);
                    });
                }
                _ => {
                    svg.rect(x, base - h, bin_w, h, &bar);
                }
            }
        }
        svg.line(
            (LEFT, base),
            (LEFT + plot_w, base),
            &Style::stroke("black", 1.0),
        );
        svg.text(
            LEFT - 10.0,
            top + PANEL / 2.0 - 6.0,
            13.0,
            Anchor::End,
            "black",
            label,
        );
        let info = match templar_nav::eval::metrics::median(errors) {
            Some(m) => {
                let x = x_of(m);
                svg.line((x, top + 6.0), (x, base), &Style::stroke("#d62728", 2.0));
                format!("n = {}, median {:.1}%", errors.len(), 100.0 * m)
            }
            None => "no successes".to_owned(),
        };
        svg.text(
            LEFT - 10.0,
            top + PANEL / 2.0 + 10.0,
            10.0,
            Anchor::End,
            "#555",
            &info,
        );
        svg.text(
            LEFT - 10.0,
            top + PANEL / 2.0 + 24.0,
            10.0,
            Anchor::End,
            "#555",
            &format!("peak bin {}", peak as usize),
        );
    }
    let axis_y = TOP + PANEL * rows.len().max(1) as f32 - 18.0;
    for k in 0..=5 {
        let v = max * f64::from(k) / 5.0;
        let x = x_of(v);
        svg.line((x, axis_y), (x, axis_y + 5.0), &Style::stroke("black", 1.0));
        svg.text(
            x,
            axis_y + 18.0,
            10.0,
            Anchor::Middle,
            "black",
            &format!("{:.0}%", 100.0 * v),
        );
    }
    svg.text(
        LEFT + plot_w / 2.0,
        axis_y + 34.0,
        11.0,
        Anchor::Middle,
        "black",
        "path length error (L - L*) / L*",
    );
    if let Some(footnote) = footnote {
        svg.text(8.0, height - 8.0, 9.0, Anchor::Start, "#555", footnote);
    }
    svg
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bin_links_point_at_the_bins_page_anchors() {
        let rows = vec![("a".to_owned(), vec![0.0, 0.01, 0.5])];
        let svg = draw_rows(3, &rows, None, Some(&["a".to_owned()])).finish();
        let max = x_max(&rows);
        for v in [0.0, 0.5] {
            let href = format!("{BINS_PAGE}#{}", bin_anchor("a", bin_of(v, max, BINS)));
            assert!(svg.contains(&format!("href=\"{href}\"")), "{href}");
        }
        // Two non-empty bins (0.0 and 0.01 share the first), two links.
        assert_eq!(svg.matches("<a href=").count(), 2);
        assert!(!draw_error_rows(3, &rows, None).finish().contains("<a "));
    }

    #[test]
    fn bins_clamp_outliers_to_the_ends() {
        let counts = bin_counts(&[-0.01, 0.0, 0.05, 0.15, 5.0, f64::NAN], 0.2, 4);
        assert_eq!(counts, vec![2, 1, 0, 3]);
    }
}
