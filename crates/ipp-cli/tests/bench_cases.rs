//! `ipp bench net`'s demo cases time exactly the embedded demo's network and shapes, so a
//! change of the demo's schedule cannot leave the bench measuring something else.
#![cfg(test)]

use ipp_al_erfnet::ExperimentConfig;
use ipp_bench::net::{DEMO_CASES, DEMO_WIDTH, Work};

#[test]
fn demo_cases_match_the_embedded_demo() {
    let demo = ExperimentConfig::demo().unwrap();
    assert_eq!(demo.network.width_multiplier, DEMO_WIDTH);
    let [side, _] = demo.simulator.sensor.resolution;
    let mc_batch = demo
        .network
        .mc_batch_size
        .min(demo.network.num_mc_epistemic);
    let expected = [
        (Work::McForward, mc_batch, side),
        (Work::TrainStep, demo.training.batch_size, side),
    ];
    for (case, (work, batch, px)) in DEMO_CASES.iter().zip(expected) {
        assert!(case.demo);
        assert_eq!(
            (case.work, case.batch, case.px),
            (work, batch as i64, px as i64),
            "{}",
            case.name()
        );
    }
}
