//! scratch
mod common;
use common::*;
use gimbalctl_core::*;

fn hold<C: Controller<f64> + Clone>(c: C, substeps: u32, model: FrictionModel, secs: f64) -> Vec<Sample<f64>> {
    let mut pp = PlantParams::<f64>::default();
    pp.substeps = substeps;
    pp.friction.model = model;
    let lp = loop_params(Signal3::zero(), Signal3::uniform(AxisSignal::always(sin_pi_t(0.08))));
    let mut cl = ClosedLoop::new(plant_with(pp, PlantState::default()), c, lp).unwrap();
    run(&mut cl, samples_in(secs))
}
fn open(substeps: u32, model: FrictionModel, secs: f64) -> Vec<PlantState<f64>> {
    let mut pp = PlantParams::<f64>::default();
    pp.substeps = substeps;
    pp.friction.model = model;
    let mut p = plant_with(pp, PlantState::default());
    let d = |t: f64| Vector3::new(0.08 * (std::f64::consts::PI * t).sin(), 0.07 * (std::f64::consts::PI * t * 1.3).sin(), 0.075 * (std::f64::consts::PI * t*0.8).cos());
    (0..samples_in(secs)).map(|k| { p.step(&Vector3::zeros(), k as f64 * 1e-3, 1e-3, d).unwrap(); *p.state() }).collect()
}
fn diff(a: &[Sample<f64>], b: &[Sample<f64>]) -> f64 {
    a.iter().zip(b).map(|(x, y)| max_abs(&(x.state.angles - y.state.angles))).fold(0.0, f64::max)
}
fn diffo(a: &[PlantState<f64>], b: &[PlantState<f64>]) -> f64 {
    a.iter().zip(b).map(|(x, y)| max_abs(&(x.angles - y.angles))).fold(0.0, f64::max)
}
#[test]
fn a() {
    let ns = [10u32, 20, 40, 80, 160];
    for model in [FrictionModel::StickSlip, FrictionModel::Karnopp] {
        let r: Vec<_> = ns.iter().map(|&n| open(n, model, 3.0)).collect();
        let maxang = r[2].iter().map(|x| max_abs(&x.angles)).fold(0.0, f64::max);
        let stuck = r[2].iter().filter(|x| x.rates.iter().any(|v| *v == 0.0)).count();
        println!("open {model:?} maxang {maxang:.3e} stuck {stuck}: {:?}", (0..4).map(|i| diffo(&r[i], &r[i+1])).collect::<Vec<_>>());
    }
    let c = SlidingMode::new(SlidingModeParams::<f64>::gftsmc()).unwrap();
    let r: Vec<_> = std::thread::scope(|sc| {
        let hs: Vec<_> = [40u32, 80, 160].iter().map(|&n| { let c = c.clone(); sc.spawn(move || hold(c, n, FrictionModel::StickSlip, 2.0)) }).collect();
        hs.into_iter().map(|h| h.join().unwrap()).collect()
    });
    println!("gftsmc 40-80 {:.3e} 80-160 {:.3e} 40-160 {:.3e}", diff(&r[0], &r[1]), diff(&r[1], &r[2]), diff(&r[0], &r[2]));
}
