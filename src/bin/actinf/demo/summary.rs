//! The demo's markdown report: the settings, the map table, the navigation table and
//! the timings.

use super::*;
use mapping::MapRun;
use navigate::{EpisodeResult, NavTimings};
use std::fmt::Write as _;

pub(super) fn mean(v: impl Iterator<Item = f64>) -> f64 {
    let (s, n) = v.fold((0.0, 0usize), |(s, n), x| (s + x, n + 1));
    if n == 0 { 0.0 } else { s / n as f64 }
}

/// Turns on the spot over all moving steps of the episodes (steps-weighted).
pub(super) fn pooled_turn_share(episodes: &[&EpisodeResult]) -> f64 {
    let (turns, moved) = episodes
        .iter()
        .map(|e| e.turn_steps())
        .fold((0, 0), |a, b| (a.0 + b.0, a.1 + b.1));
    turns as f64 / moved.max(1) as f64
}

pub(super) fn markdown(
    args: &DemoArgs,
    source: &ModelSource,
    runs: &[MapRun],
    eps: &[EpisodeResult],
    oracle: &[EpisodeResult],
    nav: &NavTimings,
    t: &Timing,
) -> String {
    let mut s = String::new();
    header(&mut s, args, source);
    map_table(&mut s, args, runs);
    navigation_table(&mut s, args, eps, oracle);
    episode_table(&mut s, eps);
    timings(&mut s, runs, nav, t);
    figures(&mut s);
    s
}

/// The title, the command line that reproduces the run and the state-space model used.
fn header(s: &mut String, args: &DemoArgs, source: &ModelSource) {
    let _ = writeln!(
        s,
        "# Hierarchical active inference in the warehouse (paper 003)\n"
    );
    let _ = writeln!(
        s,
        "Command: `actinf demo --frames {} --episodes {} --location-episodes {} --seed {} --state-weight {} --nav-map {}{}` ({} frames at 200 ms = {:.1} min of driving).\n",
        args.frames,
        args.episodes,
        args.location_episodes,
        args.seed,
        args.state_weight,
        args.nav_map,
        args.model
            .as_ref()
            .map(|p| format!(" --model {}", p.display()))
            .unwrap_or_default(),
        args.frames,
        args.frames as f64 * 0.2 / 60.0
    );
    let model = match source {
        ModelSource::Shipped => "the pre-trained warehouse model embedded in the crate (`shipped::warehouse()`, 64×48 px, d = 32; trained by `actinf train ssm`, commands in README.md)".to_string(),
        ModelSource::File(p) => format!("checkpoint `{}`", p.display()),
        ModelSource::Untrained(seed) => format!(
            "**untrained** networks (seed {seed}): the latent state is a random projection of the image, not a learned place code, so G_low plans on the pose term alone"
        ),
    };
    let _ = writeln!(s, "State-space model: {model}.\n");
}

/// The map table: one row of [`MapStats`](mapping::MapStats) per variant, and what the
/// columns mean.
fn map_table(s: &mut String, args: &DemoArgs, runs: &[MapRun]) {
    let _ = writeln!(s, "## Maps (same drive, three models)\n");
    let _ = writeln!(
        s,
        "| model | nodes | links | loop-closure links | shortcut links (wrong) | relocalisations | scan-aligned | wrong closures (> 1 m) | wrongly merged nodes | map RMSE after similarity (m) | scale | map memory | per node |"
    );
    let _ = writeln!(s, "|---|---|---|---|---|---|---|---|---|---|---|---|---|");
    for r in runs {
        let m = &r.stats;
        let _ = writeln!(
            s,
            "| {} | {} | {} | {} | {} ({}) | {} | {} | {} | {} | {:.2} | {:.2} | {:.1} KiB | {:.0} B |",
            m.variant.label(),
            m.nodes,
            m.links,
            m.loop_closures,
            m.shortcuts,
            m.wrong_shortcuts,
            m.relocalisations,
            m.scan_offsets,
            m.wrong_closures,
            m.wrong_nodes,
            m.map_rmse,
            m.align_scale,
            m.memory_bytes as f64 / 1024.0,
            m.bytes_per_node
        );
    }
    let _ = writeln!(
        s,
        "\nA relocalisation is a frame the map assigns to an existing node other than the current one (loop closures included); it is wrong when the node was created more than 1 m from where the robot truly is. Shortcut links: added after the drive between nodes less than {:.2} m apart in the map frame whose stored scans saw the straight path between them free (a place passed at two headings is otherwise two unlinked nodes); wrong: the nodes were created more than 1 m apart. Scan-aligned: relocalisations whose offset from the node came from an accepted scan alignment (the others keep the pose-cell heading offset and stand on the node). Map RMSE: node positions (relaxed map frame) against the true positions where the nodes were created, after the least-squares similarity transform. The view memory of the full model holds {:.1} KiB more.\n",
        args.shortcut_radius,
        runs[0].stats.view_bytes as f64 / 1024.0
    );
}

/// The navigation table (success, SPL and the rest per kind of goal, with and without the
/// true pose on the map) and how the episodes run.
fn navigation_table(
    s: &mut String,
    args: &DemoArgs,
    eps: &[EpisodeResult],
    oracle: &[EpisodeResult],
) {
    let _ = writeln!(s, "## Navigation (on the `{}` map)\n", args.nav_map);
    let _ = writeln!(
        s,
        "| goals | episodes | SR | SPL | Soft-SPL | mean final distance (m) | goal node created within 1 m of the goal | mean steps | high-level steps | re-plans | mean pose error (m) | turning steps |\n|---|---|---|---|---|---|---|---|---|---|---|---|"
    );
    for (label, image, set) in [
        ("images", true, eps),
        ("locations given", false, eps),
        ("images, true pose on the map", true, oracle),
        ("locations given, true pose on the map", false, oracle),
    ] {
        let sel: Vec<&EpisodeResult> = set.iter().filter(|e| e.image_goal == image).collect();
        if sel.is_empty() {
            continue;
        }
        let _ = writeln!(
            s,
            "| {} | {} | {:.2} | {:.2} | {:.2} | {:.2} | {}/{} | {:.0} | {:.1} | {:.1} | {:.2} | {:.0} % |",
            label,
            sel.len(),
            mean(sel.iter().map(|e| e.metrics.success)),
            mean(sel.iter().map(|e| e.metrics.spl)),
            mean(sel.iter().map(|e| e.metrics.soft_spl)),
            mean(sel.iter().map(|e| e.metrics.distance_to_goal)),
            sel.iter().filter(|e| e.goal_node_error <= 1.0).count(),
            sel.len(),
            mean(sel.iter().map(|e| e.steps as f64)),
            mean(sel.iter().map(|e| e.high_level_steps as f64)),
            mean(sel.iter().map(|e| e.replans as f64)),
            mean(sel.iter().map(|e| e.mean_pose_error())),
            100.0 * pooled_turn_share(&sel),
        );
    }
    let _ = writeln!(s);
    let _ = writeln!(
        s,
        "Episodes are chained: each starts where the previous one ended (the first where the drive ended). A goal is a pose the drive passed through, 3–14 m away (geodesic); the agent gets only its image, recognises it as the node with the closest latent (cosine), plans the route with G_high and follows it with G_low (9 twist policies: straight on, or turning on the spot left/right for one step or ¼, ½, ¾ of the horizon and then straight; horizon {}; 6 Monte-Carlo trajectories for the latent term, plus the closed-form pose term of eq. 12). {} The next node is the one with the least G_high cost-to-go (accrued per metre) within 2 m and 3 moves, held until reached; where the free path to it bends (recent depth scans, local Dijkstra), G_low is handed the point 1 m along that path instead; a chosen turn is carried out before G_low is asked again. It stops when its location posterior puts the goal node first and its map-frame pose is within 0.35 m of the node's (at most 40 steps of final approach). With the goal location given, the goal node is the one created nearest the goal pose (an evaluation-side choice standing in for paper 003's \"equip the robot with a goal location\"). Success: stopped within 1 m (geodesic) of the goal; {} steps at most. Pose error (evaluation only): the distance between the true position and the map-frame estimate mapped to the world by the map's similarity alignment, averaged over the steps (it includes the map's own distortion). Turning steps: turns on the spot among all steps that moved. True pose on the map (evaluation only, an upper bound): the same navigation run again, its own chained episodes from the drive's end, with the map-frame pose each step the true pose relative to the node created nearest it, composed onto that node's map pose (`--localisation oracle`); what still fails there is the map or the planner, not the pose estimate.\n",
        8,
        // validated when the settings were made
        navigate::Localisation::parse(&args.localisation).map_or("", |l| l.describe()),
        args.max_steps
    );
}

/// One row per goal episode.
fn episode_table(s: &mut String, eps: &[EpisodeResult]) {
    let _ = writeln!(
        s,
        "| # | goal | start | goal position | goal node error (m) | steps | final distance (m) | success | SPL | pose error (m) |\n|---|---|---|---|---|---|---|---|---|---|"
    );
    for (i, e) in eps.iter().enumerate() {
        let _ = writeln!(
            s,
            "| {} | {} | ({:.1}, {:.1}) | ({:.1}, {:.1}) | {:.2} | {} | {:.2} | {} | {:.2} | {:.2} |",
            i,
            if e.image_goal { "image" } else { "location" },
            e.start[0],
            e.start[1],
            e.goal[0],
            e.goal[1],
            e.goal_node_error,
            e.steps,
            e.metrics.distance_to_goal,
            e.metrics.success,
            e.metrics.spl,
            e.mean_pose_error()
        );
    }
}

/// The timing table: totals and milliseconds per frame or navigation step.
fn timings(s: &mut String, runs: &[MapRun], nav: &NavTimings, t: &Timing) {
    let _ = writeln!(s, "\n## Timings\n");
    let f = t.frames.max(1) as f64;
    let ns = nav.steps.max(1) as f64;
    let _ = writeln!(
        s,
        "| component | total (s) | per frame/step (ms) |\n|---|---|---|"
    );
    let _ = writeln!(
        s,
        "| set-up (scene, geodesic fields) | {:.2} | |",
        t.setup_s
    );
    // one timing row: total seconds and milliseconds per frame or step
    let mut row = |label: &str, total: f64, per: f64| {
        let _ = writeln!(s, "| {label} | {total:.2} | {:.2} |", 1e3 * total / per);
    };
    row("drive: rendering", t.render_s, f);
    row(
        "drive: state-space model (batched encoder, posterior, prior memory)",
        t.ssm_s,
        f,
    );
    row("drive: expert and robot", t.drive_s, f);
    for r in runs {
        let label = r.stats.variant.label();
        row(
            &format!("map ({label}): pose cells + views"),
            r.stats.pose_s,
            f,
        );
        row(&format!("map ({label}): experience map"), r.stats.map_s, f);
    }
    let _ = writeln!(s, "| navigation: goal recognition | {:.2} | |", nav.goal_s);
    let mut row = |label: &str, total: f64| {
        let _ = writeln!(s, "| {label} | {total:.2} | {:.2} |", 1e3 * total / ns);
    };
    row("navigation: rendering", nav.render_s);
    row("navigation: state-space model", nav.ssm_s);
    row("navigation: pose cells + views + localisation", nav.pose_s);
    row("navigation: localise + G_high route + G_low", nav.plan_s);
    let _ = writeln!(s, "| figures | {:.2} | |", t.fig_s);
    let _ = writeln!(s, "| **whole run** (before figures) | {:.1} | |", t.total_s);
}

/// The list of the figures and files the run wrote.
fn figures(s: &mut String) {
    let _ = writeln!(
        s,
        "\n## Figures\n\n* `map_full.svg|png`, `map_odometry_only.svg|png`, `map_latent_only.svg|png`, `map_no_scan.svg|png`: floor plan, true drive (grey), experience map after the best similarity transform (blue nodes and links).\n* `navigation.svg|png`: three goal episodes (given locations first): planned route over the aligned map (green), trajectory (red), starts (blue) and goals (green dots).\n* `map.json`: the full model's map (reloaded and checked by the run).\n* `map_nodes.csv`: the navigated map's nodes, true pose where each was created beside its relaxed map pose.\n* `navigation_trace.csv`: one row per navigation step (goal node, true and estimated pose, location, next node, action, collision)."
    );
}
