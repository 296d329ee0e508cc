//! Generates every procedural apartment of both splits and reports room counts and
//! free area: `cargo run --release --example apartments_check`.
use actinf::world::scenes::{APARTMENT_TEST, APARTMENT_TRAIN, Split, apartment};
use actinf::world::{OccupancyGrid, SemanticClass};

fn main() -> actinf::Result<()> {
    for (split, n) in [
        (Split::Train, APARTMENT_TRAIN),
        (Split::Test, APARTMENT_TEST),
    ] {
        let (mut min_free, mut max_free, mut rugs) = (f64::MAX, 0.0f64, 0usize);
        for i in 0..n {
            let s = apartment(split, i)?;
            let g = OccupancyGrid::from_scene(&s, 0.05, 0.18)?;
            let free = g.occupied.iter().filter(|o| !**o).count() as f64 * g.cell_area();
            min_free = min_free.min(free);
            max_free = max_free.max(free);
            rugs += s
                .objects
                .iter()
                .filter(|o| o.class == SemanticClass::Floor)
                .count();
        }
        println!(
            "{split:?}: {n} layouts, robot free area {min_free:.1}-{max_free:.1} m^2, {:.1} rooms (rugs) per layout",
            rugs as f64 / n as f64
        );
    }
    Ok(())
}
