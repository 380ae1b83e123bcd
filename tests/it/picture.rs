//! The rig picture (rig.svg) and the self-contained report.html.

use crate::fixtures::{model, noisy, scratch, simulate};
use nalgebra::Vector3;
use wirecal::bench::Infeasible;
use wirecal::bench::{Outcome, Reading, Simulation, Visit, VisitTruth, Wire};
use wirecal::identify::calibrate::{self, CalibrationSpec};
use wirecal::kinematics;
use wirecal::model::poses;
use wirecal::report::{Report, picture};
use wirecal::truth::{Perturbation, Truth};

/// `(x, y)` of every `<circle>` titled `TITLE`, in document order.
fn circles(svg: &str, title: &str) -> Vec<(f64, f64)> {
    let attr = |line: &str, name: &str| -> f64 {
        let from = line.find(&format!(" {name}=\"")).unwrap() + name.len() + 3;
        line[from..from + line[from..].find('"').unwrap()]
            .parse()
            .unwrap()
    };
    svg.lines()
        .filter(|l| l.starts_with("<circle") && l.contains(&format!("<title>{title}</title>")))
        .map(|l| (attr(l, "cx"), attr(l, "cy")))
        .collect()
}

/// The points of every `<polyline>` titled `TITLE` (or starting so), in document order.
fn polylines(svg: &str, title: &str) -> Vec<Vec<(f64, f64)>> {
    svg.lines()
        .filter(|l| l.starts_with("<polyline") && l.contains(&format!("<title>{title}")))
        .map(|l| {
            let from = l.find("points=\"").unwrap() + 8;
            l[from..from + l[from..].find('"').unwrap()]
                .split(' ')
                .map(|p| {
                    let (x, y) = p.split_once(',').unwrap();
                    (x.parse().unwrap(), y.parse().unwrap())
                })
                .collect()
        })
        .collect()
}

/// A bench run of two visits built by hand: one measured, one where wires S2
/// and S3 rub, so the picture shows the second with both marked.
fn simulation() -> (Simulation, [f64; 6]) {
    let model = model("isotropic", None);
    let truth = Truth::draw(&model, &Perturbation::DEFAULT, 5);
    let x = &truth.params;
    let visit = |index: usize, q: [f64; 6], outcome: Outcome| {
        let tool = kinematics::tool_frame(&model, x, &q);
        let wires = model
            .rig()
            .sensors
            .iter()
            .map(|s| {
                let end = tool.point(&kinematics::gripper_point(&model, x, s.gripper));
                Wire {
                    // A lip 5 mm off the nozzle hole, as the bench's reels have.
                    exit: x
                        .fixed_rows::<3>(model.layout().ground(s.ground))
                        .into_owned()
                        + Vector3::new(0.0, 0.0, 0.005),
                    end,
                    angle: 0.1,
                    length: 1.0,
                    tension: 3.0,
                }
            })
            .collect();
        Visit {
            index,
            q: q.into(),
            outcome,
            move_steps: 0,
            settle_steps: 0,
            dwell_start: 0.0,
            dwell_end: 0.0,
            truth: VisitTruth {
                q_drive: q.into(),
                q: q.into(),
                tool,
                wires,
            },
        }
    };
    let q1 = [0.2, -0.3, 0.4, 0.1, 0.5, -0.2];
    let q2 = [-0.3, 0.2, -0.1, 0.4, -0.5, 0.3];
    let n = model.n_sensors();
    let rub = Infeasible::WiresTooClose {
        a: "S2".into(),
        b: "S3".into(),
        distance: 5e-4,
        clearance: 1e-3,
    };
    let range = Infeasible::JointRange {
        joint: 2,
        q: 3.0,
        range: (-2.0, 2.0),
    };
    let visits = vec![
        visit(
            1,
            q1,
            Outcome::Measured(Reading {
                counts: vec![0; n],
                metres: vec![0.0; n],
            }),
        ),
        visit(2, q2, Outcome::Infeasible(vec![rub, range])),
    ];
    let sim = Simulation {
        model,
        truth,
        visits,
        steps: 0,
        sim_time: 0.0,
        route: Default::default(),
    };
    (sim, q2)
}

#[test]
fn the_rig_picture_projects_the_bench_geometry_and_marks_the_wires_that_cannot_measure() {
    let (sim, q) = simulation();
    let (model, x) = (&sim.model, &sim.truth.params);
    let svg = picture::of_simulation(&sim);
    // Two views (front: x right, z up; top: x right, y up), one scale: each
    // nozzle's dot is at `(c_x + s·x, c_y − s·up)` in its view, with `s` and
    // the centres fitted on the first two sensors and checked on the rest.
    let sensors = &model.rig().sensors;
    let world: Vec<Vector3<f64>> = sensors
        .iter()
        .map(|s| {
            x.fixed_rows::<3>(model.layout().ground(s.ground))
                .into_owned()
        })
        .collect();
    let mut scales = Vec::new();
    for (view, up) in [(0, 2), (1, 1)] {
        let px: Vec<(f64, f64)> = sensors
            .iter()
            .map(|s| circles(&svg, &format!("{} nozzle", s.name))[view])
            .collect();
        // The two nozzles farthest apart in the view fix the scale best.
        let apart = |i: usize, j: usize| {
            (world[i].x - world[j].x).powi(2) + (world[i][up] - world[j][up]).powi(2)
        };
        let n = world.len();
        let (a, b) = (0..n)
            .flat_map(|i| (0..n).map(move |j| (i, j)))
            .max_by(|p, q| apart(p.0, p.1).total_cmp(&apart(q.0, q.1)))
            .unwrap();
        let scale = ((px[b].0 - px[a].0).powi(2) + (px[b].1 - px[a].1).powi(2)).sqrt()
            / ((world[b].x - world[a].x).powi(2) + (world[b][up] - world[a][up]).powi(2)).sqrt();
        let (cx, cy) = (px[a].0 - scale * world[a].x, px[a].1 + scale * world[a][up]);
        for (p, w) in px.iter().zip(&world) {
            // The SVG's coordinates are rounded to 0.1 px, the fit's two points too.
            assert!(
                (p.0 - (cx + scale * w.x)).abs() < 0.25,
                "view {view}: {p:?} vs {w:?}"
            );
            assert!(
                (p.1 - (cy - scale * w[up])).abs() < 0.25,
                "view {view}: {p:?} vs {w:?}"
            );
        }
        // The shown pose's wire ends are the gripper points through the bench's tool frame.
        let tool = sim.visits[1].truth.tool;
        for s in sensors {
            let end = tool.point(&kinematics::gripper_point(model, x, s.gripper));
            let lines = polylines(&svg, &s.name);
            // The home pose's wires first (outline), then the shown pose's.
            let last = *lines[2 * view + 1].last().unwrap();
            assert!(
                (last.0 - (cx + scale * end.x)).abs() < 0.25
                    && (last.1 - (cy - scale * end[up])).abs() < 0.25,
                "{}: {last:?}",
                s.name
            );
        }
        scales.push(scale);
    }
    assert!(
        (scales[0] - scales[1]).abs() < 1e-3 * scales[0],
        "{scales:?}"
    );
    // The robot is drawn by the kinematics at the bench's settled angles, which
    // must put the gripper where the bench's frame has it.
    let drawn = kinematics::tool_frame(model, x, &q);
    assert!((drawn.p - sim.visits[1].truth.tool.p).norm() < 1e-12);
    // The second visit is shown (its wires could not measure): S2 and S3 red
    // and dashed with the reason, in both views; the others not.
    let red: Vec<&str> = svg
        .lines()
        .filter(|l| l.starts_with("<polyline") && l.contains("#d62728"))
        .collect();
    assert_eq!(red.len(), 4, "{red:#?}");
    assert!(
        red.iter()
            .all(|l| l.contains("<title>S2: ") || l.contains("<title>S3: "))
    );
    assert!(red.iter().all(|l| l.contains("0.5 mm apart")));
    // Both reasons in the legend: the joint's, which no wire shows, as a cross.
    // Numbered by its place in the visits, as report.json's `infeasible` numbers it.
    assert!(svg.contains("robot at pose 1 (not measured)"), "{svg}");
    assert!(
        svg.contains(">×</text>") && svg.contains("joint 3"),
        "{svg}"
    );
}

#[test]
fn the_html_report_holds_every_table_and_figure_and_loads_nothing() {
    let model = model("isotropic", None);
    let truth = Truth::draw(&model, &Perturbation::DEFAULT, 3);
    let set = poses::uniform(&model.rig().workspace, 40, 2);
    let readings = noisy(&simulate(&model, &truth.params, &set), 1e-4, 4);
    let spec = CalibrationSpec {
        splits: vec![30, 40],
        ..CalibrationSpec::default()
    };
    let splits = calibrate::calibrate(&model, &set, &readings, &spec, None).unwrap();
    let mut report = Report::new(&model, "simulation", set.len(), splits).unwrap();
    let x = model.nominal_params();
    let home = picture::Posed {
        label: "home".into(),
        q: model.rig().home,
        wires: picture::straight_wires(&model, &x, &model.rig().home),
        faint: true,
        reasons: Vec::new(),
    };
    report.figures.push(wirecal::report::Figure {
        file: picture::FILE,
        caption: "the rig <at home>".into(),
        svg: picture::svg("rig", &model, &x, &[home]),
    });
    let plots = report.plots();
    report.figures.extend(plots);
    let dir = scratch("report-html");
    report.write(&dir).unwrap();
    let md = std::fs::read_to_string(dir.join("report.md")).unwrap();
    let html = std::fs::read_to_string(dir.join("report.html")).unwrap();
    // Every figure is a file, shown in the Markdown and inline in the page.
    assert_eq!(report.figures.len(), 4);
    for f in &report.figures {
        assert_eq!(std::fs::read_to_string(dir.join(f.file)).unwrap(), f.svg);
        assert!(md.contains(&format!("]({})", f.file)), "{}", f.file);
    }
    assert_eq!(html.matches("<svg ").count(), report.figures.len());
    assert_eq!(html.matches("<figcaption>").count(), report.figures.len());
    assert!(html.contains("<figcaption>the rig &lt;at home&gt;</figcaption>"));
    // As many tables as the Markdown has (one `|---|` rule each), none left as text.
    let tables = md.lines().filter(|l| l.starts_with("|---")).count();
    assert!(tables >= 2);
    assert_eq!(html.matches("<table>").count(), tables);
    assert!(!html.contains("|---") && !html.contains("!["));
    // Nothing to fetch: no source or link leaves the page, and its policy forbids loads.
    for attr in ["src=", "href=", "url(", "@import"] {
        assert!(!html.contains(attr), "the page holds {attr}");
    }
    assert!(html.contains("default-src 'none'"));
    std::fs::remove_dir_all(&dir).unwrap();
}
