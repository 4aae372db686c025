//! The obstacle step allocates nothing per frame once warmed up: 100 frames of
//! `ObstacleStep::from_edge_map_into` (the HRI loop's entry) on a 160×120 scene, with the
//! force smoothing after it, for each footprint kind and both force combinations.

use wavegate::Plane;
use wavegate::edges::EdgeMap;
use wavegate::edges::wavelet_edges::{WaveletEdgeWorkspace, wavelet_edges_into};
use wavegate::robot::{Combine, ForceLaw, ForceOptions};
use wavegate::robot::{Footprint, Point};
use wavegate::robot::{ForceFilter, SmoothingOptions};
use wavegate::robot::{ObstacleReading, ObstacleStep, ObstacleStepOptions, ObstacleWorkspace};

use crate::allocations_in;

/// A dark room with a bright block whose edge moves a pixel per frame (so every frame's
/// mask differs and the chain filter, the scan and the force all do real work).
fn scene(frame: usize) -> Plane<u8> {
    let edge = 100 + frame % 20;
    Plane::from_fn(160, 120, |x, y| {
        if x >= edge || (y < 20 && x > 30) {
            210
        } else {
            40
        }
    })
}

#[test]
fn a_warmed_obstacle_step_allocates_nothing() {
    let maps: Vec<EdgeMap> = (0..20)
        .map(|i| {
            let mut map = EdgeMap::new(0, 0);
            let options = ObstacleStepOptions::default();
            wavelet_edges_into(
                &scene(i),
                &options.mask.edges,
                &mut WaveletEdgeWorkspace::new(),
                &mut map,
            )
            .expect("the edges of a valid frame");
            map
        })
        .collect();
    let footprints = [
        Footprint::Point(Point::new(60.0, 100.0)),
        Footprint::Circle {
            centre: Point::new(60.0, 100.0),
            radius: 10.0,
        },
        Footprint::Polygon(vec![
            Point::new(50.0, 90.0),
            Point::new(70.0, 90.0),
            Point::new(70.0, 110.0),
            Point::new(50.0, 110.0),
        ]),
    ];
    for footprint in &footprints {
        for combine in [Combine::Nearest, Combine::Sectors] {
            let options = ObstacleStepOptions {
                force: ForceOptions {
                    combine,
                    ..ForceOptions::for_influence(ForceLaw::Khatib, 100.0)
                },
                ..Default::default()
            };
            let step =
                ObstacleStep::new(footprint, 160, 120, None, &options).expect("a valid step");
            let (mut ws, mut out) = (ObstacleWorkspace::new(), ObstacleReading::new());
            let mut filter =
                ForceFilter::new(&SmoothingOptions::default()).expect("valid smoothing");
            // Warm-up: every buffer grows to its frame size.
            for map in &maps {
                step.from_edge_map_into(map, &mut ws, &mut out)
                    .expect("a warm-up frame");
            }
            let mut failed = false;
            let counted = allocations_in(|| {
                for i in 0..100 {
                    failed |= step
                        .from_edge_map_into(&maps[i % maps.len()], &mut ws, &mut out)
                        .is_err();
                    failed |= filter.update(out.force, 1.0 / 30.0).is_err();
                }
            });
            assert!(!failed, "{footprint:?} {combine:?}: a frame failed");
            assert_eq!(
                counted, 0,
                "{footprint:?} {combine:?}: {counted} allocations in 100 warmed frames"
            );
        }
    }
}
