//! `hsg report`'s learning curves, as the paper's Figures 2 and 4 draw them: training return
//! against environment steps, one line per config (the mean over its seeds, in bins of steps)
//! with a band from the lowest to the highest seed, and the demonstrations' return as a dashed
//! line when the runs' config names a `demos` folder. PNG and SVG through plotters, whose text
//! needs a system font (fontconfig; the development image has DejaVu).

use std::path::{Path, PathBuf};

use plotters::coord::Shift;
use plotters::prelude::*;

use crate::error::{Error, Result};
use crate::train::OptionEnd;

/// Bins of the x axis.
const BINS: usize = 50;

/// One config's curve: per bin, the mean, lowest and highest seed's mean return.
#[derive(Debug, Clone, PartialEq)]
pub struct Curve {
    /// The config's name.
    pub config: String,
    /// Per bin: (bin end in steps, mean, min, max) over the seeds.
    pub points: Vec<(f64, f64, f64, f64)>,
}

/// The (step, return) of every episode in `run`'s metrics.csv.
fn episodes(run: &Path) -> Result<RunEpisodes> {
    let records = crate::train::read_metrics(&run.join("metrics.csv"))?;
    Ok(records.iter().map(|r| (r.step as f64, r.ret)).collect())
}

/// Mean return per bin of `width` steps (a bin without an episode ending in it repeats the
/// previous bin's; before the first episode, 0).
fn binned(episodes: &[(f64, f64)], width: f64) -> Vec<f64> {
    let mut sums = vec![(0.0, 0usize); BINS];
    for &(step, ret) in episodes {
        let b = ((step / width).ceil() as usize).clamp(1, BINS) - 1;
        sums[b].0 += ret;
        sums[b].1 += 1;
    }
    let mut last = 0.0;
    sums.into_iter()
        .map(|(sum, n)| {
            if n > 0 {
                last = sum / n as f64;
            }
            last
        })
        .collect()
}

/// Per bin of `width` steps: (bin end, mean, lowest, highest) over the runs' binned values.
fn over_runs(per_run: &[Vec<f64>], width: f64) -> Vec<(f64, f64, f64, f64)> {
    (0..BINS)
        .map(|b| {
            let values: Vec<f64> = per_run.iter().map(|r| r[b]).collect();
            let mean = values.iter().sum::<f64>() / values.len().max(1) as f64;
            let (lo, hi) = values.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, c), &v| (a.min(v), c.max(v)));
            ((b + 1) as f64 * width, mean, lo, hi)
        })
        .collect()
}

/// The (step, mean return) of every evaluation in `run`'s evals.csv (none without one).
fn evaluations(run: &Path) -> Result<RunEpisodes> {
    let path = run.join("evals.csv");
    if !path.exists() {
        return Ok(Vec::new());
    }
    Ok(crate::train::read_evals(&path)?.iter().map(|e| (e.step as f64, e.mean_return)).collect())
}

/// The eval-return curves of the configs of `groups` whose runs evaluated while training
/// (`eval_every`), binned as [`curves`] bins episodes; empty when none did.
pub fn eval_curves(groups: &[(String, Vec<PathBuf>)]) -> Result<Vec<Curve>> {
    let mut evaluated = Vec::new();
    for (config, runs) in groups {
        let per_run: Vec<RunEpisodes> = runs.iter().map(|r| evaluations(r)).collect::<Result<_>>()?;
        let per_run: Vec<RunEpisodes> = per_run.into_iter().filter(|e| !e.is_empty()).collect();
        if !per_run.is_empty() {
            evaluated.push((config.clone(), per_run));
        }
    }
    Ok(curves_of(evaluated))
}

/// Draws eval-return curves ([`eval_curves`]) into `dir/eval-curves.png` and `.svg`.
pub fn draw_evals(curves: &[Curve], demos: Option<f64>, dir: &Path) -> Result<()> {
    let title = "Eval return while training (eval_every; mean over seeds; band: lowest to highest seed)";
    draw_returns(curves, demos, dir, "eval-curves", (title, "eval mean return"))
}

/// Draws return curves with the demos' return dashed as `dir/NAME.png` and `.svg`, with its
/// (title, y axis).
fn draw_returns(
    curves: &[Curve],
    demos: Option<f64>,
    dir: &Path,
    name: &str,
    (title, y_desc): (&str, &str),
) -> Result<()> {
    let figure = Figure { title, y_desc, reference: demos, y_range: None };
    draw_figure(curves, &figure, dir, name)
}

/// One run's episodes as (step at its end, return).
type RunEpisodes = Vec<(f64, f64)>;

/// The curves of `groups` (config name, its runs), over a common x axis up to the longest run;
/// each config's curve ends with its own longest run (a 2M-step config beside a 4.5M-step one
/// is not drawn flat to 4.5M).
pub fn curves(groups: &[(String, Vec<PathBuf>)]) -> Result<Vec<Curve>> {
    let all: Vec<Vec<RunEpisodes>> = groups
        .iter()
        .map(|(_, runs)| runs.iter().map(|r| episodes(r)).collect::<Result<_>>())
        .collect::<Result<_>>()?;
    Ok(curves_of(groups.iter().map(|(c, _)| c.clone()).zip(all).collect()))
}

/// [`curves`] from each config's runs' (step, return) episodes.
fn curves_of(groups: Vec<(String, Vec<RunEpisodes>)>) -> Vec<Curve> {
    let last_step = |runs: &[RunEpisodes]| runs.iter().flatten().map(|e| e.0).fold(0.0, f64::max);
    let max_step = groups.iter().map(|(_, runs)| last_step(runs)).fold(1.0, f64::max);
    let width = max_step / BINS as f64;
    groups
        .into_iter()
        .map(|(config, runs)| {
            let per_run: Vec<Vec<f64>> = runs.iter().map(|e| binned(e, width)).collect();
            let end = last_step(&runs);
            let mut points = over_runs(&per_run, width);
            // Bins that start after the config's last episode hold no data of its own.
            points.retain(|p| p.0 - width < end);
            Curve { config, points }
        })
        .collect()
}

/// The demonstrations' mean return, when `run`'s config.toml names a `demos` folder whose CSVs
/// have a `reward` column (None otherwise).
pub fn demos_return(run: &Path) -> Option<f64> {
    let config: toml::Table = std::fs::read_to_string(run.join("config.toml")).ok()?.parse().ok()?;
    let folder = PathBuf::from(config.get("demos")?.as_str()?);
    let mut returns = Vec::new();
    for entry in std::fs::read_dir(&folder).ok()? {
        let path = entry.ok()?.path();
        if path.extension().is_some_and(|x| x == "csv") {
            for demo in crate::demo::read_demonstrations(&path).ok()? {
                let c = demo.column_index("reward")?;
                returns.push((0..demo.len()).map(|t| demo.row(t)[c]).sum::<f64>());
            }
        }
    }
    (!returns.is_empty()).then(|| returns.iter().sum::<f64>() / returns.len() as f64)
}

/// What one figure shows.
struct Figure<'a> {
    title: &'a str,
    y_desc: &'a str,
    /// The demos' value, dashed.
    reference: Option<f64>,
    /// A fixed y range (else from the data, from 0).
    y_range: Option<(f64, f64)>,
}

/// Draws `curves` (and the demos' return) into `dir/curves.png` and `dir/curves.svg`.
pub fn draw(curves: &[Curve], demos: Option<f64>, dir: &Path) -> Result<()> {
    let title = "Training return (mean over seeds; band: lowest to highest seed)";
    draw_returns(curves, demos, dir, "curves", (title, "return per episode"))
}

/// Draws `figure` of `curves` as `dir/NAME.png` and `dir/NAME.svg`.
fn draw_figure(curves: &[Curve], figure: &Figure<'_>, dir: &Path, name: &str) -> Result<()> {
    std::fs::create_dir_all(dir).map_err(|source| Error::Write { path: dir.to_path_buf(), source })?;
    let png = dir.join(format!("{name}.png"));
    let svg = dir.join(format!("{name}.svg"));
    let failed = |path: &Path, e: String| Error::Failed(format!("{}: cannot draw: {e}", path.display()));
    plot(&BitMapBackend::new(&png, (960, 600)).into_drawing_area(), curves, figure).map_err(|e| failed(&png, e))?;
    plot(&SVGBackend::new(&svg, (960, 600)).into_drawing_area(), curves, figure).map_err(|e| failed(&svg, e))?;
    Ok(())
}

/// Per config, each option's success rate over time: the fraction of its calls (not the fixed
/// controller's acting-only ones) ending in a bin that reached the subgoal, averaged over the
/// config's seeds; drawn as `dir/options-CONFIG.png` and `.svg`, a line per option. Returns the
/// figures drawn (flat configs have none).
pub fn draw_option_success(groups: &[(String, Vec<PathBuf>)], dir: &Path) -> Result<usize> {
    let mut drawn = 0;
    for (config, runs) in groups {
        let calls: Vec<Vec<(f64, String, bool)>> = runs.iter().map(|r| option_calls(r)).collect::<Result<_>>()?;
        if calls.iter().all(Vec::is_empty) {
            continue;
        }
        let max_step = calls.iter().flatten().map(|c| c.0).fold(1.0, f64::max);
        let width = max_step / BINS as f64;
        let mut ids: Vec<&String> = calls.iter().flatten().map(|c| &c.1).collect();
        ids.sort();
        ids.dedup();
        let curves: Vec<Curve> = ids
            .iter()
            .map(|id| {
                let per_run: Vec<Vec<f64>> = calls
                    .iter()
                    .map(|run| {
                        let outcomes: Vec<(f64, f64)> =
                            run.iter().filter(|c| &c.1 == *id).map(|c| (c.0, f64::from(u8::from(c.2)))).collect();
                        binned(&outcomes, width)
                    })
                    .collect();
                // A line per option: the band (the seeds' spread) is left out, as ten bands would hide it.
                let points =
                    over_runs(&per_run, width).into_iter().map(|(x, mean, _, _)| (x, mean, mean, mean)).collect();
                Curve { config: (*id).clone(), points }
            })
            .collect();
        let title = format!("{config}: each option's success rate in training (mean over {} seeds)", runs.len());
        let figure = Figure {
            title: &title,
            y_desc: "calls that reached the subgoal",
            reference: None,
            y_range: Some((0.0, 1.0)),
        };
        draw_figure(&curves, &figure, dir, &format!("options-{config}"))?;
        drawn += 1;
    }
    Ok(drawn)
}

/// (step, option id, reached) of each learning call in `run`'s options.csv (none without one).
fn option_calls(run: &Path) -> Result<Vec<(f64, String, bool)>> {
    let path = run.join("options.csv");
    if !path.exists() {
        return Ok(Vec::new());
    }
    let calls = crate::train::read_option_calls(&path)?.into_iter().filter(|c| !c.acting_only);
    Ok(calls.map(|c| (c.step as f64, c.option, c.end == OptionEnd::Reached)).collect())
}

fn plot<B: DrawingBackend>(
    root: &DrawingArea<B, Shift>,
    curves: &[Curve],
    figure: &Figure<'_>,
) -> std::result::Result<(), String> {
    let e = |e: DrawingAreaErrorKind<B::ErrorType>| e.to_string();
    let demos = figure.reference;
    root.fill(&WHITE).map_err(e)?;
    let max_x = curves.iter().flat_map(|c| c.points.iter().map(|p| p.0)).fold(1.0, f64::max);
    let (lo, hi) = figure.y_range.unwrap_or_else(|| {
        let values = curves.iter().flat_map(|c| c.points.iter().flat_map(|p| [p.2, p.3])).chain(demos);
        let (lo, hi) = values.fold((0.0f64, 1.0f64), |(a, b), v| (a.min(v), b.max(v)));
        (lo, hi * 1.05)
    });
    let mut chart = ChartBuilder::on(root)
        .caption(figure.title, ("sans-serif", 22))
        .margin(16)
        .x_label_area_size(44)
        .y_label_area_size(60)
        .build_cartesian_2d(0f64..max_x, lo..hi)
        .map_err(e)?;
    chart
        .configure_mesh()
        .x_desc("environment steps")
        .y_desc(figure.y_desc)
        .x_label_formatter(&|x| if *x >= 1e6 { format!("{:.1}M", x / 1e6) } else { format!("{:.0}k", x / 1e3) })
        .draw()
        .map_err(e)?;
    for (i, c) in curves.iter().enumerate() {
        let color = Palette99::pick(i).to_rgba();
        if c.points.iter().any(|p| p.2 != p.3) {
            let band: Vec<(f64, f64)> =
                c.points.iter().map(|p| (p.0, p.3)).chain(c.points.iter().rev().map(|p| (p.0, p.2))).collect();
            chart.draw_series(std::iter::once(Polygon::new(band, color.mix(0.18)))).map_err(e)?;
        }
        chart
            .draw_series(LineSeries::new(c.points.iter().map(|p| (p.0, p.1)), color.stroke_width(2)))
            .map_err(e)?
            .label(c.config.clone())
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], color.stroke_width(2)));
    }
    if let Some(d) = demos {
        // Dashed: 20 dashes across the axis.
        for k in 0..20 {
            let start = k as f64 * max_x / 20.0;
            let dash = [(start, d), (start + max_x / 40.0, d)];
            chart.draw_series(LineSeries::new(dash, BLACK.stroke_width(1))).map_err(e)?;
        }
        chart
            .draw_series(std::iter::once(PathElement::new(vec![(0.0, d), (0.0, d)], BLACK)))
            .map_err(e)?
            .label(format!("demonstrations ({d:.0})"))
            .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], BLACK));
    }
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::LowerRight)
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .draw()
        .map_err(e)?;
    root.present().map_err(e)?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Regression: h-DQN's 4.5M-step runs (pretraining included) drew every 2M-step config flat
    /// from 2M to 4.5M.
    #[test]
    fn a_shorter_configs_curve_ends_where_its_runs_end() {
        let long = vec![(1000.0, 1.0), (45_000.0, 2.0)];
        let short = vec![(1000.0, 5.0), (20_000.0, 6.0)];
        let c = curves_of(vec![("long".into(), vec![long]), ("short".into(), vec![short])]);
        let width = 45_000.0 / BINS as f64;
        assert_eq!(c[0].points.len(), BINS);
        let last = c[1].points.last().unwrap().0;
        assert!(last >= 20_000.0 && last < 20_000.0 + width, "the short curve ends at {last}");
        assert_eq!(c[1].points.last().unwrap().1, 6.0);
    }

    #[test]
    fn bins_average_their_episodes_and_carry_the_last_value_over_empty_ones() {
        let width = 10.0;
        let b = binned(&[(5.0, 1.0), (9.0, 3.0), (31.0, 10.0)], width);
        assert_eq!(&b[..5], &[2.0, 2.0, 2.0, 10.0, 10.0]);
        assert_eq!(b.len(), BINS);
    }
}
