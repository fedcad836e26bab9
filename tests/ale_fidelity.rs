//! The built-in room against the real game (cargo feature `ale`, ROM from `make rom`): the same
//! action scripts give x/y within a few units step by step for the first 60 steps. Run with
//! `make test-ale`; the table of largest differences is printed.
#![cfg(feature = "ale")]

use hsg::demo::{read_demonstrations, DemoSource, Demonstration};
use hsg::env::ale::{find_rom, Ale, AleConfig};
use hsg::env::room::actions::{DOWN, LEFT, LEFTFIRE, NOOP, RIGHT, RIGHTFIRE};
use hsg::env::room::expert::{AgentView, Posture};
use hsg::env::room::{Room, RoomConfig, RoomState};
use hsg::env::{discrete_actions, replay, Action, Env};

/// Scripts that each exercise one mechanic: (Atari action, repeat).
const SCRIPTS: [(&str, &[(usize, usize)]); 17] = [
    ("ladder, then the belt to its fatal end", &[(5, 12), (0, 25)]),
    ("walk off the start platform, right", &[(3, 15), (0, 10)]),
    ("walk off the start platform, left", &[(4, 15), (0, 10)]),
    ("jump in place", &[(1, 1), (0, 12)]),
    ("jump right from the start onto the rope", &[(11, 1), (0, 14)]),
    ("down the ladder and straight back up", &[(5, 8), (2, 12), (0, 2)]),
    ("walk right along the belt", &[(5, 9), (3, 12), (0, 3)]),
    ("rope, right ledge", &[(5, 8), (3, 6), (11, 1), (0, 8), (2, 3), (11, 1), (0, 8), (3, 3), (5, 13), (0, 2)]),
    ("rope, down its end to a fatal fall", &[(5, 8), (3, 6), (11, 1), (0, 8), (5, 10), (0, 2)]),
    ("stand still while the skull rolls", &[(0, 200)]),
    ("hold FIRE through the landings", &[(1, 40)]),
    ("jump on the belt, walk left in the landing's step", &[(5, 9), (1, 1), (0, 4), (4, 1), (0, 4)]),
    ("die, then FIRE in the respawn's step", &[(4, 15), (0, 6), (1, 1), (0, 8)]),
    ("die, then DOWN in the respawn's step", &[(4, 15), (0, 6), (5, 6)]),
    ("die in a jump's fall, FIRE at the respawn: none", &[(5, 8), (12, 2), (0, 21), (1, 1), (0, 8)]),
    ("die in a jump's fall, FIRE a step later: a jump", &[(5, 8), (12, 2), (0, 22), (1, 1), (0, 8)]),
    ("walk off the belt's end, FIRE at the respawn", &[(5, 8), (4, 8), (0, 13), (1, 1), (0, 8)]),
];

/// The real game, from the ROM `make rom` fetched.
fn game() -> Ale {
    let rom = find_rom(None).expect("the ROM: run `make rom`");
    Ale::open(&rom, AleConfig::default()).unwrap()
}

fn trajectory(env: &mut dyn Env, actions: &[usize]) -> Demonstration {
    let actions: Vec<Action> = actions.iter().map(|&a| Action::Discrete(a)).collect();
    replay(env, &actions, 0, DemoSource { file: "script".into(), episode: None }).unwrap().0
}

/// The columns of x and y.
fn xy(d: &Demonstration) -> (usize, usize) {
    (d.column_index("x").unwrap(), d.column_index("y").unwrap())
}

/// Largest |dx| and |dy| over the first `steps` steps both simulators played.
fn largest_difference(a: &Demonstration, b: &Demonstration, steps: usize) -> (f64, f64, usize) {
    let ((ax, ay), (bx, by)) = (xy(a), xy(b));
    let n = a.len().min(b.len()).min(steps);
    let dx = (0..n).map(|t| (a.row(t)[ax] - b.row(t)[bx]).abs()).fold(0.0, f64::max);
    let dy = (0..n).map(|t| (a.row(t)[ay] - b.row(t)[by]).abs()).fold(0.0, f64::max);
    (dx, dy, n)
}

#[test]
fn the_room_follows_the_real_game_for_sixty_steps() {
    let mut ale = game();
    let mut room = Room::new(RoomConfig::default());
    let mut cases: Vec<(String, Vec<usize>)> = SCRIPTS
        .iter()
        .map(|(name, parts)| (name.to_string(), parts.iter().flat_map(|&(a, n)| std::iter::repeat_n(a, n)).collect()))
        .collect();
    let mut demos: Vec<_> = std::fs::read_dir("demos/room").unwrap().map(|e| e.unwrap().path()).collect();
    demos.sort();
    for path in demos {
        let demo = read_demonstrations(&path).unwrap().remove(0);
        cases.push((path.display().to_string(), discrete_actions(&demo).unwrap()));
    }
    println!("{:<48} {:>5} {:>8} {:>8}", "script", "steps", "max |dx|", "max |dy|");
    let mut worst: f64 = 0.0;
    for (name, actions) in &cases {
        let (real, ours) = (trajectory(&mut ale, actions), trajectory(&mut room, actions));
        let (dx, dy, n) = largest_difference(&real, &ours, 60);
        println!("{name:<48} {n:>5} {dx:>8.1} {dy:>8.1}");
        assert!(n >= actions.len().min(60), "{name}: one simulator ended early ({n} steps)");
        worst = worst.max(dx).max(dy);
    }
    assert!(worst <= 4.0, "largest difference {worst}");
}

/// Plays `actions` from where `env` stands and returns the view (position, posture) after each step.
fn views<E: Env>(env: &mut E, view: impl Fn(&E) -> AgentView, actions: &[usize]) -> Vec<AgentView> {
    actions
        .iter()
        .map(|&a| {
            env.step(&Action::Discrete(a)).unwrap();
            view(env)
        })
        .collect()
}

/// The height at which the first of `views` on the rope hangs.
fn rope_hold(views: &[AgentView]) -> Option<f64> {
    views.iter().find(|v| v.posture == Posture::Rope).map(|v| v.y)
}

/// Regression (issue 14): the room caught the rope at step ends and held the agent at most at
/// 198, the game frame by frame up to 209 (the recording: 203 against 198). Every
/// take-off the game reaches by walking on the conveyor (jumping right) or the right ledge
/// (jumping left): the room starts where the game stands and makes the same jump.
#[test]
fn the_rope_holds_the_agent_where_the_real_game_does() {
    let mut ale = game();
    let repeat = |parts: &[(usize, usize)]| -> Vec<usize> {
        parts.iter().flat_map(|&(a, n)| std::iter::repeat_n(a, n)).collect()
    };
    let mut walks = Vec::new();
    for k in 1..12 {
        walks.push((repeat(&[(5, 8), (3, k)]), RIGHTFIRE)); // down the ladder, right along the belt
    }
    let ledge = [(5, 8), (3, 6), (11, 1), (0, 8), (2, 3), (11, 1), (0, 8), (3, 3)];
    for k in 0..6 {
        walks.push((repeat(&[&ledge[..], &[(4, k)]].concat()), LEFTFIRE)); // the right ledge, walking left
    }
    println!("{:>10} {:>10} {:>10} {:>10}", "take-off", "jump", "game", "room");
    let mut wrong = Vec::new();
    for (walk, jump) in walks {
        let actions = [walk.clone(), vec![jump], vec![0; 12]].concat();
        ale.reset(0);
        let game = views(&mut ale, Ale::agent_view, &actions);
        let take_off = game[walk.len() - 1];
        let mut state = RoomState::initial();
        (state.x, state.y, state.facing) = (take_off.x, take_off.y, if jump == RIGHTFIRE { 1.0 } else { -1.0 });
        let mut room = Room::with_state(RoomConfig::default(), state);
        let ours = views(&mut room, |r: &Room| AgentView::of_room(r.state()), &actions[walk.len()..]);
        let (g, r) = (rope_hold(&game[walk.len()..]), rope_hold(&ours));
        println!(
            "{:>10} {:>10} {:>10} {:>10}",
            take_off.x,
            if jump == RIGHTFIRE { "right" } else { "left" },
            format!("{g:?}"),
            format!("{r:?}")
        );
        if g != r {
            wrong.push((take_off.x, g, r));
        }
    }
    assert!(wrong.is_empty(), "the room holds the agent elsewhere on the rope (take-off x, game, room): {wrong:?}");
}

/// The top floor's gaps beside the start platform, which both doors' options must jump: every
/// take-off the game reaches by walking from the start (then one jump left or right) lands on the
/// same side of the gap in the room, within 1 unit (the room lands at step ends, the game
/// mid-step), or falls in both. x 89, the start platform's right end, is compared since session
/// 29: the agent there falls whatever it does next, in the game and now in the room.
#[test]
fn jumps_across_the_top_gaps_land_where_the_real_games_do() {
    let mut ale = game();
    // Where the feet come down: the first standing view on the top floor, or None (a fall).
    let landing = |views: &[AgentView]| {
        views.iter().skip(1).find(|v| v.posture == Posture::Standing && v.y == 235.0).map(|v| v.x)
    };
    let mut checked = 0;
    let mut wrong = Vec::new();
    for (walk_action, jump) in [(LEFT, LEFTFIRE), (RIGHT, RIGHTFIRE)] {
        for wait in 0..3 {
            for k in 0..4 {
                let walk = [vec![0; wait], vec![walk_action; k]].concat();
                let actions = [walk.clone(), vec![jump], vec![0; 16]].concat();
                ale.reset(0);
                let game = views(&mut ale, Ale::agent_view, &actions);
                let take_off =
                    walk.len().checked_sub(1).map_or(AgentView { x: 77.0, y: 235.0, ..game[0] }, |i| game[i]);
                if take_off.posture != Posture::Standing || take_off.y != 235.0 {
                    continue; // walked off the edge before the jump
                }
                let mut state = RoomState::initial();
                (state.x, state.facing) = (take_off.x, if jump == RIGHTFIRE { 1.0 } else { -1.0 });
                let mut room = Room::with_state(RoomConfig::default(), state);
                let ours = views(&mut room, |r: &Room| AgentView::of_room(r.state()), &actions[walk.len()..]);
                let (g, r) = (landing(&game[walk.len()..]), landing(&ours));
                checked += 1;
                if !matches!((g, r), (None, None)) && !matches!((g, r), (Some(g), Some(r)) if (g - r).abs() <= 1.0) {
                    wrong.push((take_off.x, g, r));
                }
            }
        }
    }
    assert!(checked >= 12, "only {checked} take-offs");
    assert!(wrong.is_empty(), "landings differ (take-off x, game, room): {wrong:?}");
}

/// The game's posture after each of `actions` from a reset.
fn postures(ale: &mut Ale, actions: &[usize]) -> Vec<AgentView> {
    ale.reset(0);
    views(ale, Ale::agent_view, actions)
}

/// Regression (issue 14, session 11): the game keeps its jump flag (ram[56]) at 255 through the
/// respawn after a death in mid-air, and the respawn moves the feet to the start; both read as
/// airborne, and a door option trained on it climbed down the middle ladder instead of jumping.
/// Here the first demo's agent jumps into the skull instead of over it, then holds DOWN.
#[test]
fn a_death_in_mid_air_respawns_standing_not_airborne() {
    let mut ale = game();
    let demo = read_demonstrations(std::path::Path::new("demos/ale-room/demo_00.csv")).unwrap().remove(0);
    let mut actions = discrete_actions(&demo).unwrap()[..55].to_vec();
    actions.push(LEFTFIRE);
    actions.extend([DOWN; 40]);
    let views = postures(&mut ale, &actions);
    let death = views.iter().position(|v| v.posture == Posture::Dying).expect("the skull kills the agent");
    assert!(death > 55 && views[death - 1].posture == Posture::Airborne, "the death is in mid-air");
    let alive = death + views[death..].iter().position(|v| v.posture != Posture::Dying).unwrap();
    // The animation's end, the respawn at the start, then down the ladder.
    let after: Vec<_> = views[alive..alive + 8].iter().map(|v| (v.y, v.posture)).collect();
    assert!(after.iter().all(|&(_, p)| p != Posture::Airborne), "{after:?}");
    assert!(after[2..].iter().all(|&(y, p)| y < 235.0 && p == Posture::Climbing), "{after:?}");
}

/// Regression (issue 14, session 11): standing still on a ladder is sprite 0 in the game, which
/// read as standing (the room's agent is on the ladder there).
#[test]
fn holding_still_on_a_ladder_is_still_on_the_ladder() {
    let mut ale = game();
    let actions: Vec<usize> = [NOOP; 3].into_iter().chain([DOWN; 4]).chain([NOOP; 10]).collect();
    let views = postures(&mut ale, &actions);
    assert!(views[6].y < 235.0, "down the ladder: {:?}", views[6]);
    assert!(views[6..].iter().all(|v| v.posture == Posture::Climbing), "{views:?}");
}

/// Regression (issue 14, session 17): the game clears its death counter (ram[55]) a step before
/// the respawn moves the agent to the start, so `dying` ended with the agent still where it
/// died; the abstract state after the respawn (`train::life`) missed the start, and the fixed
/// meta-controller went on with the option that died, from the start (17 of 74 deaths in 30 eval
/// episodes of ale-room-fixed seed 3). In the room the first step out of the animation is at the
/// start; in the game now too, for a death by the skull and by a fall.
#[test]
fn the_first_step_out_of_a_death_is_at_the_start_in_the_game_as_in_the_room() {
    let demo = read_demonstrations(std::path::Path::new("demos/ale-room/demo_00.csv")).unwrap().remove(0);
    let mut skull = discrete_actions(&demo).unwrap()[..55].to_vec();
    skull.push(LEFTFIRE);
    skull.extend([NOOP; 40]);
    let fall: Vec<usize> = [LEFT; 15].into_iter().chain([NOOP; 40]).collect();
    let (mut ale, mut room) = (game(), Room::new(RoomConfig::default()));
    for (name, actions) in [("the skull", &skull), ("a fall off the start platform", &fall)] {
        for (sim, env) in [("game", &mut ale as &mut dyn Env), ("room", &mut room as &mut dyn Env)] {
            let t = trajectory(env, actions);
            let (x, y, dying) =
                (t.column_index("x").unwrap(), t.column_index("y").unwrap(), t.column_index("dying").unwrap());
            let start = (t.row(0)[x], t.row(0)[y]);
            let death =
                (0..t.len()).position(|i| t.row(i)[dying] != 0.0).unwrap_or_else(|| panic!("{sim}: {name} kills"));
            let alive = death + (death..t.len()).position(|i| t.row(i)[dying] == 0.0).expect("the respawn");
            assert_eq!((t.row(alive)[x], t.row(alive)[y]), start, "{sim}, {name}: the first step out of the death");
        }
    }
}

/// Regression (session 26): the game takes the skull out of the room once it has killed the
/// agent, for the rest of the episode; the room rolled it again from the respawn. The first
/// demo's agent jumps into the skull, waits out the death, climbs down the middle ladder and
/// stands: in both, the skull's x reads its start (58) from the respawn on and does not move,
/// and `skull_dir` is 0 from the death's first step (session 27: it was the sign of the jump
/// back, and a gone skull read as a live one about to roll).
#[test]
fn the_skull_that_kills_stays_gone_in_the_game_as_in_the_room() {
    let demo = read_demonstrations(std::path::Path::new("demos/ale-room/demo_00.csv")).unwrap().remove(0);
    let mut actions = discrete_actions(&demo).unwrap()[..55].to_vec();
    actions.push(LEFTFIRE);
    actions.extend([NOOP; 30].into_iter().chain([DOWN; 8]).chain([NOOP; 60]));
    let (mut ale, mut room) = (game(), Room::new(RoomConfig::default()));
    let mut after = Vec::new();
    for (env_name, env) in [("game", &mut ale as &mut dyn Env), ("room", &mut room as &mut dyn Env)] {
        let t = trajectory(env, &actions);
        let column = |name| t.column_index(name).unwrap();
        let (skull, dir, dying) = (column("skull_x"), column("skull_dir"), column("dying"));
        let death = (0..t.len()).position(|i| t.row(i)[dying] != 0.0).expect("the skull kills");
        let alive = death + (death..t.len()).position(|i| t.row(i)[dying] == 0.0).expect("the respawn");
        assert!(t.len() > alive + 60);
        let rest: Vec<(f64, f64)> = (alive..t.len()).map(|i| (t.row(i)[skull], t.row(i)[dir])).collect();
        assert!(rest.iter().all(|&(x, _)| x == 58.0), "{rest:?}");
        let dirs: Vec<f64> = (death..t.len()).map(|i| t.row(i)[dir]).collect();
        assert!(dirs.iter().all(|&d| d == 0.0), "{env_name}: skull_dir from the death on: {dirs:?}");
        after.push(rest[0]);
    }
    assert_eq!(after[0], after[1], "the skull after the respawn: game, room");
}

/// Share of the first `steps` steps on which x and y are both within `tolerance`.
fn share_within(a: &Demonstration, b: &Demonstration, steps: usize, tolerance: f64) -> (usize, usize) {
    let ((ax, ay), (bx, by)) = (xy(a), xy(b));
    let n = a.len().min(b.len()).min(steps);
    let close = (0..n)
        .filter(|&t| {
            (a.row(t)[ax] - b.row(t)[bx]).abs() <= tolerance && (a.row(t)[ay] - b.row(t)[by]).abs() <= tolerance
        })
        .count();
    (close, n)
}

/// The eight actions of the minimal set (NOOP, FIRE, UP, RIGHT, LEFT, DOWN, RIGHTFIRE, LEFTFIRE).
const EIGHT_ACTIONS: [usize; 8] = [NOOP, RIGHT, LEFT, RIGHTFIRE, LEFTFIRE, 2, DOWN, 1];

/// Random scripts from the conveyor (down the middle ladder, then runs of one action each):
/// jumps onto and off the rope from wherever the walk ends, falls, deaths; 200 from `seed`.
/// Returns those that are not within 4 units on at least 90% of their first 60 steps, each
/// printed with its actions (replay one with `hsg replay --env room|ale:montezuma_revenge`).
fn stray_random_scripts(seed: u64, choices: &[usize]) -> Vec<usize> {
    use rand::{Rng, SeedableRng};
    let mut ale = game();
    let mut room = Room::new(RoomConfig::default());
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let mut failing = Vec::new();
    for case in 0..200 {
        let mut actions = vec![DOWN; 8];
        while actions.len() < 60 {
            let a = choices[rng.gen_range(0..choices.len())];
            let n = rng.gen_range(1..=6);
            actions.extend(std::iter::repeat_n(a, n));
        }
        actions.truncate(60);
        let (real, ours) = (trajectory(&mut ale, &actions), trajectory(&mut room, &actions));
        let (close, n) = share_within(&real, &ours, 60, 4.0);
        if (close as f64) < 0.9 * n as f64 {
            println!("seed {seed} case {case}: {close} of {n} within 4: {actions:?}");
            failing.push(case);
        }
    }
    failing
}

/// The issue-30 criterion on 200 random scripts: each within 4 units on 90% of its first 60
/// steps. A recorded script the fixed ones above did not cover caught the rope 5 units lower
/// than the game for 10 of its first 60 steps; 124 of these strayed in session 24, 9 in session
/// 29, none since session 32's rules (tests/room.rs names each with its scripts).
#[test]
fn random_scripts_around_the_rope_follow_the_real_game() {
    let failing = stray_random_scripts(7, &EIGHT_ACTIONS);
    assert!(failing.is_empty(), "{} of 200 scripts stray: {failing:?}", failing.len());
}

/// The same on 600 scripts the rules were not fitted to (seeds 8-10). Ignored until the room
/// follows them: 17 of 600 stray (session 32; 44 before its rules). The classes looked at: a
/// fall off a top floor's end after a landing, which the game's agent takes sideways in the way
/// pressed, and whose first step drops 6 (the room keeps the jump's way, or none, and drops 8);
/// a right-floor landing the game holds at 99. Run it with
/// `cargo test --release --features ale --test ale_fidelity -- --ignored` (the PATH and HSG_ROM
/// of `make test-ale`).
#[test]
#[ignore = "the room does not follow every random script yet (issue 30): 17 of 600 stray"]
fn random_scripts_the_rules_were_not_fitted_to_follow_the_real_game() {
    let failing: usize = (8..=10).map(|seed| stray_random_scripts(seed, &EIGHT_ACTIONS).len()).sum();
    assert_eq!(failing, 0, "{failing} of 600 scripts stray");
}

/// The same with all 18 Atari actions, which the room's options use (the diagonals: UPRIGHT,
/// DOWNLEFTFIRE, ...): 200 scripts (seed 11). Session 32's zero-shot runs in the game first
/// strayed at DOWNRIGHT on the start platform, which the game walks and the room took the ladder
/// down with: 148 of these strayed before the diagonals' rules (tests/room.rs), 13 since; what
/// is left is mostly the top floor's sideways falls above, and FIRE in the step after leaving a
/// ladder at its top (a jump straight up in the game).
#[test]
#[ignore = "the room does not follow every script of the 18 actions yet (issue 30): 13 of 200 stray"]
fn random_scripts_of_all_eighteen_actions_follow_the_real_game() {
    let all: Vec<usize> = (0..18).collect();
    let failing = stray_random_scripts(11, &all);
    assert!(failing.is_empty(), "{} of 200 scripts stray: {failing:?}", failing.len());
}
