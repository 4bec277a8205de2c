//! Headless render of `report.html` with Debian's Chromium: the page must paint (the PNG is
//! decoded and must not be blank), the Pareto figure and the recommendation section must be
//! in the rendered DOM, and the Pareto SVG must paint its markers.
//!
//! Without Chromium the test fails with a message saying what is missing (`scripts/test.sh`
//! installs it: `apt-get install -y chromium`). Set `CHROMIUM` to use a browser binary
//! outside `PATH`. Chromium is run by [`reports::render_check`].

use std::fs::{self, File};
use std::io::BufReader;
use std::path::Path;

use reports::render_check::{chromium_for_test, dump_dom, screenshot};
use reports::{ReportInput, write_all};

const WIDTH: u32 = 1200;
const HEIGHT: u32 = 3000;

/// Decoded RGB pixels of a PNG, with its size.
fn decode_rgb(path: &Path) -> (u32, u32, Vec<[u8; 3]>) {
    let mut decoder = png::Decoder::new(BufReader::new(File::open(path).unwrap()));
    decoder.set_transformations(png::Transformations::normalize_to_color8());
    let mut reader = decoder.read_info().unwrap();
    let mut buf = vec![0; reader.output_buffer_size().unwrap()];
    let info = reader.next_frame(&mut buf).unwrap();
    let channels = info.color_type.samples();
    let mut pixels = Vec::with_capacity((info.width * info.height) as usize);
    for row in buf[..info.buffer_size()].chunks(info.line_size) {
        for px in row[..info.width as usize * channels].chunks(channels) {
            pixels.push(match channels {
                1 | 2 => [px[0]; 3],
                _ => [px[0], px[1], px[2]],
            });
        }
    }
    (info.width, info.height, pixels)
}

fn luma(p: [u8; 3]) -> f64 {
    0.299 * f64::from(p[0]) + 0.587 * f64::from(p[1]) + 0.114 * f64::from(p[2])
}

fn near(p: [u8; 3], c: [u8; 3], tol: i32) -> bool {
    p.iter()
        .zip(c)
        .all(|(a, b)| (i32::from(*a) - i32::from(b)).abs() <= tol)
}

#[test]
fn report_renders_in_headless_chromium() {
    let bin = chromium_for_test();
    let work = Path::new(env!("CARGO_TARGET_TMPDIR")).join("chromium");
    let _ = fs::remove_dir_all(&work);
    let out = work.join("report");
    let input = ReportInput::example();
    write_all(&input, &out).unwrap();
    let html = fs::canonicalize(out.join("report.html")).unwrap();
    let url = format!("file://{}", html.display());

    // 1. Screenshot: decode it and check it is not blank.
    let png_path = work.join("report.png");
    screenshot(&bin, &work, "screenshot", &url, (WIDTH, HEIGHT), &png_path);
    let (w, h, pixels) = decode_rgb(&png_path);
    assert_eq!((w, h), (WIDTH, HEIGHT), "screenshot size");
    let n = pixels.len() as f64;
    let mean = pixels.iter().map(|p| luma(*p)).sum::<f64>() / n;
    let var = pixels
        .iter()
        .map(|p| (luma(*p) - mean).powi(2))
        .sum::<f64>()
        / n;
    let ink = pixels.iter().filter(|p| luma(**p) < 160.0).count() as f64 / n;
    let mut colours: Vec<[u8; 3]> = pixels.iter().map(|p| p.map(|c| c >> 4)).collect();
    colours.sort_unstable();
    colours.dedup();
    assert!(
        var > 100.0,
        "screenshot looks blank: luma variance {var:.1}"
    );
    assert!(
        ink > 0.01,
        "screenshot has almost no text: {:.2} % dark pixels",
        ink * 100.0
    );
    assert!(
        colours.len() > 20,
        "screenshot has only {} colours",
        colours.len()
    );
    // Rows of text all down the page, not one blob at the top.
    let rows_with_ink = (0..h as usize)
        .filter(|y| {
            pixels[y * w as usize..(y + 1) * w as usize]
                .iter()
                .any(|p| luma(*p) < 160.0)
        })
        .count();
    assert!(
        rows_with_ink > h as usize / 5,
        "only {rows_with_ink} of {h} pixel rows carry text or lines"
    );

    // 2. The rendered DOM holds the Pareto figure (with its SVG markers) and the
    //    recommendation section.
    let dom = dump_dom(&bin, &work, "dom", &url);
    let fig_at = dom
        .find("id=\"pareto-plot\"")
        .expect("rendered DOM has the Pareto figure");
    let fig = &dom[fig_at..fig_at + dom[fig_at..].find("</figure>").unwrap()];
    assert!(
        fig.contains("<svg") && fig.contains("<circle"),
        "Pareto SVG with markers"
    );
    let rec_at = dom
        .find("id=\"recommendation\"")
        .expect("rendered DOM has the recommendation section");
    let rec = &dom[rec_at..rec_at + dom[rec_at..].find("</section>").unwrap()];
    assert!(rec.contains("6E") && rec.contains("Selection rule"));
    assert_eq!(
        dom.matches("<svg").count(),
        7,
        "seven inline plots in the DOM"
    );
    for id in ["tornado-plot", "scatter-plot"] {
        let at = dom
            .find(&format!("id=\"{id}\""))
            .unwrap_or_else(|| panic!("rendered DOM has id=\"{id}\""));
        let fig = &dom[at..at + dom[at..].find("</figure>").unwrap()];
        assert!(
            fig.contains("<svg") && fig.matches("<rect").count() > 3,
            "{id}: an SVG with bars"
        );
    }

    // 3. The Pareto SVG paints: front (vermillion) and feasible (blue) markers are visible.
    let svg = fs::canonicalize(out.join("plots/pareto.svg")).unwrap();
    let svg_png = work.join("pareto.png");
    screenshot(
        &bin,
        &work,
        "pareto",
        &format!("file://{}", svg.display()),
        (reports::plots::WIDTH_PX, reports::plots::HEIGHT_PX),
        &svg_png,
    );
    let (_, _, px) = decode_rgb(&svg_png);
    let vermillion = px.iter().filter(|p| near(**p, [213, 94, 0], 30)).count();
    let blue = px.iter().filter(|p| near(**p, [0, 114, 178], 30)).count();
    assert!(
        vermillion > 100,
        "front markers not painted ({vermillion} px)"
    );
    assert!(blue > 100, "feasible markers not painted ({blue} px)");
}
