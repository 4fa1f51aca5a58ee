//! Writing a laid-out net as SVG: title and legend, arrows, nodes, and the
//! arrows' labels placed where they cover no node and no other label.

use std::fmt::Write;

use super::{
    class_word, rate, reached, region_text, Kind, Laid, FILLS, LEGEND_ROW_H, LEGEND_TOP, LINE_H, MARGIN,
    SMALL_H, SMALL_W,
};
use crate::net::Region;
use crate::render::{esc, open_svg, overlaps, CHAR_W};

/// A cubic Bézier's point at `t`.
fn bezier(p: [[f64; 2]; 4], t: f64) -> [f64; 2] {
    let s = 1.0 - t;
    let w = [s * s * s, 3.0 * s * s * t, 3.0 * s * t * t, t * t * t];
    [0, 1].map(|k| w.iter().zip(&p).map(|(w, q)| w * q[k]).sum())
}

/// The SVG path data of Bézier pieces.
fn path_d(pieces: &[[[f64; 2]; 4]]) -> String {
    let mut d = String::new();
    if let Some(first) = pieces.first() {
        let _ = write!(d, "M{:.1},{:.1}", first[0][0], first[0][1]);
    }
    for [_, a, b, q] in pieces {
        let _ = write!(d, " C{:.1},{:.1} {:.1},{:.1} {:.1},{:.1}", a[0], a[1], b[0], b[1], q[0], q[1]);
    }
    d
}

/// The arrows' labels (SVG), placed greedily: the path's first, then by
/// kind and success; each at the first spot along the arrow's first piece
/// (from its middle outward) that covers no node and no earlier label, or
/// at the spot that covers fewest.
fn labels(d: &Laid) -> Vec<String> {
    let (net, arrows) = (d.net, &d.arrows);
    let mut by_priority: Vec<usize> = (0..arrows.len()).collect();
    by_priority.sort_by(|&a, &b| {
        let (x, y) = (&arrows[a], &arrows[b]);
        y.kind
            .cmp(&x.kind)
            .then(rate(&net.links[y.link], y.target).total_cmp(&rate(&net.links[x.link], x.target)))
            .then(a.cmp(&b))
    });
    let mut taken: Vec<[f64; 4]> = d.rect.clone();
    let mut labels = vec![String::new(); arrows.len()];
    for &e in &by_priority {
        let a = &arrows[e];
        let l = &net.links[a.link];
        let more = if a.merged > 0 { format!(" +{}", a.merged) } else { String::new() };
        let text = format!("{} {}/{}{more}", class_word(l), reached(l, a.target), l.trials);
        let (w, h) = (text.chars().count() as f64 * SMALL_W + 4.0, SMALL_H);
        let first = d.geometry[e][0];
        let anchors: Vec<[f64; 2]> = if a.source == a.target {
            let p = first[3];
            vec![[p[0] + 6.0 + w / 2.0, p[1] - 8.0], [p[0] - 24.0 - w / 2.0, p[1] - 8.0]]
        } else {
            [0.5, 0.35, 0.65, 0.2, 0.8, 0.1, 0.9].iter().map(|&t| bezier(first, t)).collect()
        };
        let hits = |b: &[f64; 4]| taken.iter().filter(|o| overlaps(b, o)).count();
        let b = anchors
            .iter()
            .map(|c| [c[0] - w / 2.0, c[1] - h / 2.0, c[0] + w / 2.0, c[1] + h / 2.0])
            .min_by_key(|b| hits(b))
            .unwrap_or([0.0; 4]);
        taken.push(b);
        let best_class = if a.kind == Kind::Best { " best" } else { "" };
        labels[e] = format!(
            r#"<g class="label{best_class}" data-link="{}"><rect x="{:.1}" y="{:.1}" width="{w:.1}" height="{h:.1}"/><text x="{:.1}" y="{:.1}">{}</text></g>"#,
            a.link,
            b[0],
            b[1],
            (b[0] + b[2]) / 2.0,
            b[3] - 3.0,
            esc(&text)
        );
    }
    labels
}

/// The title and the legend.
fn legend(d: &Laid, svg: &mut String) {
    let net = d.net;
    let mut title = net.title();
    match d.best {
        Some(b) => {
            let _ = write!(title, "; most reliable path: success {:.2}, {} links", b.success, b.links.len());
        }
        None => title.push_str("; no path of the net reaches the goal"),
    }
    let _ = writeln!(svg, r#"<text x="{MARGIN}" y="{}" class="title">{}</text>"#, MARGIN + 6.0, esc(&title));
    let _ = writeln!(svg, r#"<g id="legend">"#);
    let row_y = |k: usize| LEGEND_TOP + LEGEND_ROW_H * k as f64;
    let gx = MARGIN;
    let note = |svg: &mut String, k: usize, text: &str| {
        let _ = writeln!(svg, r#"<text x="{}" y="{:.1}">{}</text>"#, gx + 60.0, row_y(k) + 4.0, esc(text));
    };
    let _ = writeln!(
        svg,
        r##"<rect x="{gx}" y="{:.1}" width="40" height="12" fill="#fff" stroke="#333" stroke-width="3"/>"##,
        row_y(0) - 6.0
    );
    note(svg, 0, "the start (square corners, thick outline); columns: the fewest links from the start over every outcome reached, with the most reliable path's nodes in columns 0, 1, 2, ...");
    let _ = writeln!(
        svg,
        r##"<rect x="{:.1}" y="{:.1}" width="46" height="16" rx="6" fill="none" stroke="#333"/><rect x="{gx}" y="{:.1}" width="40" height="10" rx="4" fill="#fff" stroke="#333"/>"##,
        gx - 3.0,
        row_y(1) - 8.0,
        row_y(1) - 5.0
    );
    note(
        svg,
        1,
        "a goal node (double outline); a dashed outline: not reached from the start (a column of its own)",
    );
    let mut x = gx;
    let mut regions = vec![("open".to_string(), FILLS[0])];
    regions.extend(d.holes.iter().map(|h| (format!("in hole {h}"), d.fill(&Region::InHole(h.clone())))));
    for (name, f) in &regions {
        let _ = writeln!(
            svg,
            r##"<rect x="{x:.1}" y="{:.1}" width="24" height="12" rx="4" fill="{f}" stroke="#333"/><text x="{:.1}" y="{:.1}">{}</text>"##,
            row_y(2) - 6.0,
            x + 30.0,
            row_y(2) + 4.0,
            esc(name)
        );
        x += 40.0 + name.chars().count() as f64 * CHAR_W;
    }
    let _ = writeln!(
        svg,
        r#"<text x="{x:.1}" y="{:.1}">(node fill: the region; a node's last line: its index and region)</text>"#,
        row_y(2) + 4.0
    );
    for (k, kind, width, text) in [
        (3, Kind::Best, 3.2, "the most reliable path: each link to the outcome the path takes"),
        (4, Kind::Intended, 2.0, "a link to its intended target, drawn when it reached it at least once; width: successes / trials"),
        (5, Kind::Explore, 0.9, "where no arrow enters a node from a column to its left: the most frequent outcome into it from the nearest such column"),
    ] {
        let (y, name) = (row_y(k), kind.name());
        let _ = writeln!(
            svg,
            r#"<g class="link {name}"><path d="M{gx},{y:.1} L{:.1},{y:.1}" style="stroke-width:{width}" marker-end="url(#arrow-{name})"/></g>"#,
            gx + 44.0
        );
        note(svg, k, text);
    }
    let shown: usize = d.arrows.iter().map(|a| a.merged + 1).sum();
    note(
        svg,
        6,
        "labels: the transition class, particles that reached the arrow's end / particles tried; +k: k more links between the same nodes",
    );
    note(
        svg,
        7,
        &format!(
            "{} arrows stand for {shown} of the {} links; the others never reached their intended target and are not needed to reach a node",
            d.arrows.len(),
            d.net.links.len()
        ),
    );
    let _ = writeln!(svg, "</g>");
}

/// The arrows, the path's last (on top).
fn links(d: &Laid, svg: &mut String) {
    let _ = writeln!(svg, r#"<g class="links">"#);
    let mut drawing: Vec<usize> = (0..d.arrows.len()).collect();
    drawing.sort_by_key(|&e| (d.arrows[e].kind == Kind::Best, e));
    for e in drawing {
        let a = &d.arrows[e];
        let l = &d.net.links[a.link];
        let width = match a.kind {
            Kind::Intended => format!(r#" style="stroke-width:{:.2}""#, 0.7 + 2.3 * rate(l, a.target)),
            _ => String::new(),
        };
        let motion = match l.step.fixed_distance_m {
            Some(m) => format!("{}, fixed {:.0} mm", l.step.direction_words, m * 1e3),
            None => format!("{}, up to {:.0} mm", l.step.direction_words, l.step.max_distance_m * 1e3),
        };
        let _ = writeln!(
            svg,
            r#"<g class="link {kind}" data-link="{}" data-source="{}" data-target="{}" data-merged="{}"><title>link {}: {:?} {}; {} {}/{} to #{}</title><path d="{}"{width} marker-end="url(#arrow-{kind})"/></g>"#,
            a.link,
            a.source,
            a.target,
            a.merged,
            a.link,
            l.step.command,
            esc(&motion),
            class_word(l),
            reached(l, a.target),
            l.trials,
            a.target,
            path_d(&d.geometry[e]),
            kind = a.kind.name(),
        );
    }
    let _ = writeln!(svg, "</g>");
}

/// The nodes.
fn nodes(d: &Laid, svg: &mut String) {
    let net = d.net;
    let _ = writeln!(svg, r#"<g class="nodes">"#);
    for (i, node) in net.nodes.iter().enumerate() {
        let [x0, y0, x1, y1] = d.rect[i];
        let mut class = String::from("node");
        for (c, on) in
            [(" start", i == net.start), (" goal", node.goal), (" unreachable", !d.layers.reachable[i])]
        {
            if on {
                class.push_str(c);
            }
        }
        let _ = write!(
            svg,
            r#"<g class="{class}" data-node="{i}" data-layer="{}"><title>#{i}: {} ({}; {} particles; found at depth {})</title>"#,
            d.layers.layer[i],
            esc(&node.situation),
            esc(&region_text(&node.region)),
            node.particles.len(),
            node.depth
        );
        if node.goal {
            let _ = write!(
                svg,
                r#"<rect x="{:.1}" y="{:.1}" width="{:.1}" height="{:.1}" rx="9" fill="none"/>"#,
                x0 - 3.5,
                y0 - 3.5,
                x1 - x0 + 7.0,
                y1 - y0 + 7.0
            );
        }
        let rx = if i == net.start { 0.0 } else { 6.0 };
        let _ = write!(
            svg,
            r#"<rect class="frame" x="{x0:.1}" y="{y0:.1}" width="{:.1}" height="{:.1}" rx="{rx}" fill="{}"/>"#,
            x1 - x0,
            y1 - y0,
            d.fill(&node.region)
        );
        let last = d.boxes[i].lines.len() - 1;
        for (k, line) in d.boxes[i].lines.iter().enumerate() {
            let info = if k == last { r#" class="info""# } else { "" };
            let _ = write!(
                svg,
                r#"<text x="{:.1}" y="{:.1}"{info}>{}</text>"#,
                x0 + 7.0,
                y0 + 1.0 + LINE_H * (k as f64 + 1.0),
                esc(line)
            );
        }
        let _ = writeln!(svg, "</g>");
    }
    let _ = writeln!(svg, "</g>");
}

/// The SVG document of a laid-out net.
pub(super) fn svg(d: &Laid) -> String {
    let mut svg = String::new();
    open_svg(&mut svg, d.page[0], d.page[1]);
    svg.push_str(
        "<style>\
text{font:11px sans-serif;fill:#111}.title{font:bold 14px sans-serif}\
.node rect{stroke:#333;stroke-width:1}.node.start rect.frame{stroke-width:3}\
.node.unreachable rect{stroke-dasharray:4 3}.node .info{fill:#555;font-size:10px}\
.link path{fill:none}.link.intended path{stroke:#4a5568}\
.link.explore path{stroke:#9aa5b1;stroke-width:0.9;stroke-dasharray:4 3}\
.link.best path{stroke:#d62728;stroke-width:3.2}\
.label rect{fill:#fff;fill-opacity:0.85}.label text{font-size:10px;text-anchor:middle;fill:#333}\
.label.best text{fill:#b31b1b;font-weight:bold}\
</style>\n",
    );
    svg.push_str("<defs>");
    for (id, colour, size) in
        [("intended", "#4a5568", 7.0), ("explore", "#9aa5b1", 7.0), ("best", "#d62728", 10.0)]
    {
        let _ = write!(
            svg,
            r#"<marker id="arrow-{id}" viewBox="0 0 10 10" refX="10" refY="5" markerUnits="userSpaceOnUse" markerWidth="{size}" markerHeight="{size}" orient="auto"><path d="M0,0 L10,5 L0,10 z" fill="{colour}"/></marker>"#
        );
    }
    svg.push_str("</defs>\n");
    let _ = writeln!(svg, r##"<rect width="100%" height="100%" fill="#fafafa"/>"##);
    legend(d, &mut svg);
    links(d, &mut svg);
    nodes(d, &mut svg);
    let _ = writeln!(svg, r#"<g class="labels">"#);
    for l in labels(d) {
        let _ = writeln!(svg, "{l}");
    }
    let _ = writeln!(svg, "</g>");
    let _ = writeln!(
        svg,
        "<!-- layout: {} columns, crossings between adjacent columns {} (first order {}) -->",
        d.layers.count, d.crossings[0], d.crossings[1]
    );
    svg.push_str("</svg>\n");
    svg
}
