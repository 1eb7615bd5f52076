//! Run: `cargo run --release` in tools/plotters-compare (outside the workspace). Writes both
//! SVGs here and prints their sizes and render times.
//!
//! The same figure with plotters' SVG backend and with msp-chart: an estimate error against
//! exploration number with markers, a 1 mm reference line and a legend.
use plotters::prelude::*;

fn plotters_line(error: &[(f64, f64)]) -> String {
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (640, 400)).into_drawing_area();
        root.fill(&WHITE).unwrap();
        let mut chart = ChartBuilder::on(&root)
            .caption("Estimate error", ("sans-serif", 18))
            .margin(10)
            .x_label_area_size(40)
            .y_label_area_size(50)
            .build_cartesian_2d(0.0..11.0, 0.0..22.0)
            .unwrap();
        chart
            .configure_mesh()
            .x_desc("exploration number")
            .y_desc("error (mm)")
            .draw()
            .unwrap();
        chart
            .draw_series(LineSeries::new(error.iter().copied(), &BLUE))
            .unwrap()
            .label("MSP")
            .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], BLUE));
        chart
            .draw_series(error.iter().map(|&(x, y)| Circle::new((x, y), 3, BLUE.filled())))
            .unwrap();
        chart
            .draw_series(LineSeries::new(vec![(0.0, 1.0), (11.0, 1.0)], &BLACK))
            .unwrap()
            .label("1 mm");
        chart.configure_series_labels().border_style(BLACK).draw().unwrap();
        root.present().unwrap();
    }
    svg
}

fn main() {
    let error: Vec<(f64, f64)> = (1..=10).map(|n| (n as f64, 20.0 / n as f64)).collect();
    let t0 = std::time::Instant::now();
    let mut a = String::new();
    for _ in 0..200 {
        a = plotters_line(&error);
    }
    let tp = t0.elapsed().as_secs_f64() / 200.0;
    let t0 = std::time::Instant::now();
    let mut b = String::new();
    for _ in 0..200 {
        b = msp_chart::LineChart::new("Estimate error", "exploration number", "error (mm)")
            .series(msp_chart::Series::line_points("MSP", error.clone()))
            .reference(1.0, "1 mm")
            .to_svg();
    }
    let tm = t0.elapsed().as_secs_f64() / 200.0;
    let again = plotters_line(&error);
    println!(
        "plotters: {} bytes, {:.1} us, deterministic {}; msp-chart: {} bytes, {:.1} us",
        a.len(),
        tp * 1e6,
        a == again,
        b.len(),
        tm * 1e6
    );
    std::fs::write("plotters-line.svg", &a).unwrap();
    std::fs::write("msp-chart-line.svg", &b).unwrap();
}
