//! Room simulator speed: agent steps per second on one core, with random Atari actions
//! (episodes reset when they end). Run with `cargo bench --bench room`.

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use hsg::env::room::{expert, Room, RoomConfig};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

fn bench_room(c: &mut Criterion) {
    const STEPS: usize = 100_000;
    let actions: Vec<usize> = {
        let mut rng = ChaCha8Rng::seed_from_u64(0);
        (0..STEPS).map(|_| rng.gen_range(0..18)).collect()
    };
    let mut group = c.benchmark_group("room");
    group.throughput(Throughput::Elements(STEPS as u64));
    group.bench_function("random_steps", |b| {
        let mut room = Room::new(RoomConfig::default());
        b.iter(|| {
            let mut total = 0.0;
            for &a in &actions {
                let step = room.step_atari(a);
                total += step.reward;
                if step.done() {
                    hsg::env::Env::reset(&mut room, 0);
                }
            }
            total
        })
    });
    // The expert's route exercises every mechanic (ladders, rope, jumps, skull, key, doors).
    let route = expert::actions(3);
    let repeats = STEPS / route.len();
    group.throughput(Throughput::Elements((repeats * route.len()) as u64));
    group.bench_function("expert_route", |b| {
        b.iter(|| {
            let mut total = 0.0;
            for _ in 0..repeats {
                let mut room = Room::new(RoomConfig::default());
                for &a in &route {
                    total += room.step_atari(a).reward;
                }
            }
            total
        })
    });
    #[cfg(feature = "ale")]
    {
        // The real game, same random actions (action repeat 4): the figure the room is
        // compared with. Needs the ROM (`make rom`).
        use hsg::env::{Action, Env};
        let rom = hsg::env::ale::find_rom(None).expect("the ROM: run `make rom`");
        let mut ale = hsg::env::ale::Ale::open(&rom, hsg::env::ale::AleConfig::default()).unwrap();
        let short = &actions[..2_000];
        group.throughput(Throughput::Elements(short.len() as u64));
        group.sample_size(10);
        group.bench_function("ale_random_steps", |b| {
            b.iter(|| {
                let mut total = 0.0;
                for &a in short {
                    let step = ale.step(&Action::Discrete(a)).unwrap();
                    total += step.reward;
                    if step.done() {
                        ale.reset(0);
                    }
                }
                total
            })
        });
    }
    group.finish();
}

criterion_group!(benches, bench_room);
criterion_main!(benches);
