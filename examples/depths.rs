use dlonet::exec::SceneSource;
fn main() {
    let a: Vec<String> = std::env::args().skip(1).collect();
    let src = SceneSource::load(std::path::Path::new(&a[0])).unwrap();
    let net = dlonet::net::load(std::path::Path::new(&a[1]), Some(src.nominal())).unwrap();
    let task = src.nominal().task(&net.header.task).unwrap().clone();
    let dlonet::scene::Goal::InHole { hole, end, .. } = task.goal else { return };
    let h = &src.nominal().holes()[hole];
    let end_i = |p: &dlonet::net::Particle| match end {
        dlonet::dlo::CableEnd::Start => p.nodes[0],
        dlonet::dlo::CableEnd::End => *p.nodes.last().unwrap(),
    };
    for (i, n) in net.nodes.iter().enumerate() {
        if !(n.goal || matches!(n.region, dlonet::net::Region::InHole(_))) {
            continue;
        }
        let mut ds: Vec<f64> = n
            .particles
            .iter()
            .map(|p| {
                let env = src.sample(net.header.build.level, p.seed).unwrap().environment();
                let c = env * h.center;
                let ax = env.rotation * h.axis.into_inner();
                let e = nalgebra::Point3::from(end_i(p));
                (e - c).dot(&ax)
            })
            .collect();
        ds.sort_by(f64::total_cmp);
        if ds.is_empty() {
            continue;
        }
        println!(
            "n{i} goal {} {} particles {} depth mm min {:.1} med {:.1} max {:.1}",
            n.goal,
            n.situation,
            ds.len(),
            ds[0] * 1e3,
            ds[ds.len() / 2] * 1e3,
            ds[ds.len() - 1] * 1e3
        );
    }
    println!("hole depth {:.1} mm", h.depth * 1e3);
}
