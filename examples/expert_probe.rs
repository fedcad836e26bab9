use hsg::env::room::{expert, Mode, Room, RoomConfig};
fn main() {
    let args: Vec<u64> = std::env::args().skip(1).map(|a| a.parse().unwrap()).collect();
    let (lo, hi, verbose) = (args[0], args[1], args.len() > 2);
    let mut fails = 0;
    for seed in lo..hi {
        let actions = expert::actions(seed);
        let mut room = Room::new(RoomConfig::default());
        let mut total = 0.0;
        let mut first_death = None;
        for (t, &a) in actions.iter().enumerate() {
            let before = room.state().clone();
            let s = room.step_atari(a);
            total += s.reward;
            if verbose {
                let st = room.state();
                println!(
                    "t{t} a{a} x{:.1} y{:.1} {:?} skull{:.0} dir{}",
                    st.x, st.y, st.mode, st.skull_x, st.skull_dir
                );
            }
            if first_death.is_none() && matches!(room.state().mode, Mode::Dying(_)) {
                first_death = Some((t, before.x, before.y, before.mode, before.skull_x, a));
            }
        }
        if total < 400.0 || room.state().lives < 5 {
            fails += 1;
            println!("seed {seed} return {total} death {:?}", first_death);
        }
    }
    println!("fails {fails}/{}", hi - lo);
}
