//! The `room` simulator: geometry, rules, fidelity to the real game (RAM coordinates), the
//! expert, random play, determinism.

use hsg::env::room::actions::{DOWN, FIRE, LEFT, LEFTFIRE, NOOP, RIGHT, RIGHTFIRE, UP};
use hsg::env::room::geometry::*;
use hsg::env::room::{expert, Mode, Room, RoomConfig, RoomState, DEATH_STEPS, FATAL_FALL, MOUNT_UP};
use hsg::env::{Action, Env};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

fn room() -> Room {
    Room::new(RoomConfig::default())
}

/// Presses `a` until `done(state)` holds; returns the number of steps (panics after `limit`).
fn press_until(room: &mut Room, a: usize, limit: usize, done: impl Fn(&hsg::env::room::RoomState) -> bool) -> usize {
    for n in 1..=limit {
        room.step_atari(a);
        if done(room.state()) {
            return n;
        }
    }
    panic!("not reached after {limit} presses of {a}: {:?}", room.state());
}

#[test]
fn geometry_matches_the_notes() {
    // Start platform, in RAM coordinates.
    let r = room();
    assert_eq!((r.state().x, r.state().y), (77.0, 235.0));
    assert_eq!(r.observation()[..2], [77.0, 235.0]);
    // Ladders: middle x 77 from the start platform to the conveyor; left and right ladders at
    // x 21 (measured in the real game; frame x 20-31) and 133 from the ledges (192) to the
    // bottom floor (148).
    assert_eq!((LADDERS[0].x, LADDERS[0].bottom, LADDERS[0].top), (77.0, 192.0, 235.0));
    assert_eq!((LADDERS[1].x, LADDERS[1].bottom, LADDERS[1].top), (21.0, 148.0, 192.0));
    assert_eq!((LADDERS[2].x, LADDERS[2].bottom, LADDERS[2].top), (133.0, 148.0, 192.0));
    // Rope at x 109 (frame 112); feet from 173 (its lower end, measured in the real game) up.
    assert_eq!((ROPE_X, ROPE_BOTTOM, ROPE_TOP), (109.0, 173.0, 208.0));
    // Key above the left ledge (frame x 13-19, y 99-113).
    assert_eq!((KEY.x0, KEY.x1, KEY.y0, KEY.y1), (10.0, 16.0, 215.0, 229.0));
    // Doors at frame x 20-23 and 136-139, standing on the top floor.
    assert_eq!((DOORS[0].x0, DOORS[0].x1, DOORS[0].y0), (17.0, 20.0, 235.0));
    assert_eq!((DOORS[1].x0, DOORS[1].x1, DOORS[1].y0), (133.0, 136.0, 235.0));
    // The start platform's edges are where the real game's fatal walk-offs are (63 and 89).
    let start = platform_at(77.0, 235.0).unwrap();
    assert_eq!((start.x0, start.x1), (63.0, 89.0));
    // Conveyor frame x 60-99; the real game lets the agent stand from x 56 to 100 (100 measured
    // in session 29, where the room had 98), and 56 falls at the next step.
    let conveyor = platform_at(77.0, 192.0).unwrap();
    assert_eq!(
        (conveyor.name, conveyor.x0, conveyor.x1, conveyor.falling_ends),
        ("conveyor", 56.0, 100.0, (true, false))
    );
}

#[test]
fn middle_ladder_reaches_the_conveyor_in_about_nine_steps() {
    let mut r = room();
    let n = press_until(&mut r, DOWN, 20, |s| s.mode == Mode::Standing && s.y == 192.0);
    assert!((8..=10).contains(&n), "{n} steps");
    // The belt takes the agent as it steps off (the real game reads x 76 here).
    assert_eq!(r.state().x, 76.0);
}

fn dead(s: &RoomState) -> bool {
    s.lives < 5 || matches!(s.mode, Mode::Dying(_))
}

#[test]
fn the_conveyor_carries_the_agent_left_to_a_fatal_fall() {
    let mut r = room();
    press_until(&mut r, DOWN, 20, |s| s.mode == Mode::Standing && s.y == 192.0);
    let x0 = r.state().x;
    r.step_atari(NOOP);
    assert_eq!(r.state().x, x0 - 2.0, "carried about 2 per step");
    press_until(&mut r, NOOP, 60, |s| s.mode != Mode::Standing);
    assert!(r.state().x < 57.0, "fell off the left end at x {}", r.state().x);
    press_until(&mut r, NOOP, 20, dead);
    assert_eq!(r.state().y, BOTTOM_FLOOR);
    assert_eq!(r.state().lives, 4);
}

#[test]
fn walking_off_the_start_platform_either_way_is_fatal() {
    for dir in [RIGHT, LEFT] {
        let mut r = room();
        press_until(&mut r, dir, 30, dead);
        assert_eq!(r.state().y, MIDDLE_FLOOR, "a 43-unit fall to y 192");
        const { assert!(TOP_FLOOR - MIDDLE_FLOOR > FATAL_FALL, "the walk-off is a fatal fall") };
    }
}

#[test]
fn a_life_is_lost_and_the_agent_respawns_at_the_start() {
    let mut r = room();
    press_until(&mut r, RIGHT, 30, dead);
    press_until(&mut r, NOOP, 30, |s| s.mode == Mode::Standing);
    assert_eq!((r.state().x, r.state().y, r.state().lives), (77.0, 235.0, 4));
    // Five spare lives: the sixth death ends the episode.
    let mut deaths = 1;
    loop {
        let mut ended = false;
        for _ in 0..40 {
            if r.step_atari(RIGHT).terminated {
                ended = true;
                break;
            }
            if r.state().mode == Mode::Dying(DEATH_STEPS) {
                deaths += 1;
            }
        }
        if ended {
            deaths += 1;
            break;
        }
    }
    assert_eq!(deaths, 6);
}

/// Down the ladder, right along the conveyor to x >= 88, then RIGHTFIRE.
fn to_the_rope(r: &mut Room) {
    press_until(r, DOWN, 20, |s| s.mode == Mode::Standing && s.y == 192.0);
    press_until(r, RIGHT, 30, |s| s.x >= 88.0);
    r.step_atari(RIGHTFIRE);
    press_until(r, NOOP, 15, |s| s.mode != Mode::Airborne(s.mode_index()));
    // Caught in the jump's fall, the jump latch holds for the step (as in the real game): a step
    // on the rope with FIRE released clears it, so the next FIRE jumps.
    r.step_atari(NOOP);
}

trait ModeIndex {
    fn mode_index(&self) -> usize;
}

impl ModeIndex for RoomState {
    fn mode_index(&self) -> usize {
        match self.mode {
            Mode::Airborne(i) => i,
            _ => usize::MAX,
        }
    }
}

#[test]
fn jump_from_the_ladder_bottom_catches_the_rope_at_109() {
    let mut r = room();
    to_the_rope(&mut r);
    assert_eq!(r.state().mode, Mode::Rope);
    assert_eq!(r.state().x, 109.0);
    assert!((174.0..=205.0).contains(&r.state().y));
    // UP and DOWN move along it.
    let y = r.state().y;
    r.step_atari(DOWN);
    assert!(r.state().y < y);
}

#[test]
fn jump_from_the_rope_lands_on_the_right_ledge_then_the_right_ladder_reaches_the_floor() {
    let mut r = room();
    to_the_rope(&mut r);
    assert!((188.0..=196.0).contains(&r.state().y), "caught at y {}", r.state().y);
    r.step_atari(RIGHTFIRE);
    press_until(&mut r, NOOP, 15, |s| s.mode == Mode::Standing);
    let s = r.state();
    assert_eq!(s.y, 192.0);
    // Notes: "x about 120-127"; the real game, jumping from the rope at y 204, landed at 130.
    assert!((120.0..=131.0).contains(&s.x), "landed at x {}", s.x);
    assert!(!dead(s));
    press_until(&mut r, RIGHT, 10, |s| (s.x - 133.0).abs() <= LADDER_SNAP);
    let n = press_until(&mut r, DOWN, 20, |s| s.mode == Mode::Standing && s.y == 148.0);
    assert!((9..=12).contains(&n), "{n} steps down the right ladder");
    assert_eq!(r.state().x, 133.0);
}

#[test]
fn jumping_from_the_rope_too_low_falls_to_death() {
    let mut r = room();
    to_the_rope(&mut r);
    press_until(&mut r, DOWN, 15, |s| s.y <= ROPE_BOTTOM);
    r.step_atari(RIGHTFIRE);
    press_until(&mut r, NOOP, 20, dead);
    assert_eq!(r.state().y, BOTTOM_FLOOR);
}

/// From the start over the rope and down the right ladder to the bottom floor, then left into
/// the skull without jumping, till it kills.
fn into_the_skull(r: &mut Room) {
    to_the_rope(r);
    press_until(r, UP, 10, |s| s.y >= 195.0);
    r.step_atari(RIGHTFIRE);
    press_until(r, NOOP, 15, |s| s.mode == Mode::Standing);
    press_until(r, RIGHT, 10, |s| (s.x - 133.0).abs() <= LADDER_SNAP);
    press_until(r, DOWN, 20, |s| s.mode == Mode::Standing && s.y == 148.0);
    press_until(r, LEFT, 60, dead);
}

/// The value of feature `name` in the room's observation.
fn observed(r: &Room, name: &str) -> f64 {
    r.observation()[r.feature_names().iter().position(|n| *n == name).expect(name)]
}

#[test]
fn the_skull_kills_on_contact() {
    let mut r = room();
    into_the_skull(&mut r);
    assert!((r.state().x - r.state().skull_x).abs() < SKULL_HALF_WIDTH + 4.0);
}

/// Regression (session 26): the real game takes the skull out of the room once it has killed
/// the agent (its ram[47] back at its start, 58, and still for the rest of the episode: 4,600
/// steps of an eval episode of ale-room-fixed), so the bottom floor is free; the room rolled it
/// again from the respawn. The options trained in the room never saw the state the game's agent
/// spends most of its episodes in after a first death. Regression (session 27): the observed
/// `skull_dir` was the sign of its jump back, so a gone skull read as a live one at its start
/// rolling at the middle ladder, and the game's door options waited there for it
/// (ale-room-fixed seed 3); now 0.
#[test]
fn the_skull_that_kills_the_agent_is_gone_for_the_rest_of_the_episode() {
    let mut r = room();
    into_the_skull(&mut r);
    let killed_at = r.state().skull_x;
    assert_eq!(observed(&r, "skull_dir"), 0.0, "gone from the step it kills, as the game's ram[66] skull bit");
    press_until(&mut r, NOOP, DEATH_STEPS as usize + 2, |s| !matches!(s.mode, Mode::Dying(_)));
    let s = r.state().clone();
    assert!(s.skull_gone && s.skull_x == SKULL_START, "{s:?}");
    assert_eq!(s.skull_dir, (SKULL_START - killed_at).signum(), "the sign of the skull's last change");
    assert_eq!(observed(&r, "skull_dir"), 0.0, "a gone skull does not roll");
    // Back on the bottom floor: the skull stays put and walking through its range kills no more.
    let mut on_floor = s.clone();
    (on_floor.x, on_floor.y, on_floor.mode) = (SKULL_RANGE.1 + 5.0, BOTTOM_FLOOR, Mode::Standing);
    let mut r = Room::with_state(RoomConfig::default(), on_floor);
    for _ in 0..30 {
        r.step_atari(LEFT);
        assert!(!matches!(r.state().mode, Mode::Dying(_)), "{:?}", r.state());
        assert_eq!(r.state().skull_x, SKULL_START);
    }
    assert!(r.state().x < SKULL_RANGE.0 + 10.0, "walked across the skull's range: {:?}", r.state());
    // A fall leaves the skull where it was: it rolls again from the respawn.
    let mut fall = room();
    press_until(&mut fall, LEFT, 20, dead);
    press_until(&mut fall, NOOP, DEATH_STEPS as usize + 2, |s| !matches!(s.mode, Mode::Dying(_)));
    assert!(!fall.state().skull_gone);
}

/// Regression (session 7): the observation carried the skull's x but not its direction, so an
/// option could not tell an approaching skull from a receding one (policy reuse seed 2 lost all
/// five lives jumping at it, each life the same way). `skull_dir` is the way it rolls: the sign
/// of every change of `skull_x`, and it flips at each end of the skull's range.
#[test]
fn the_observation_says_which_way_the_skull_rolls() {
    let mut r = room();
    let names = r.feature_names();
    let (x, dir) =
        (names.iter().position(|n| *n == "skull_x").unwrap(), names.iter().position(|n| *n == "skull_dir").unwrap());
    let (mut before, mut turns) = (r.observation().to_vec(), 0);
    for _ in 0..400 {
        r.step_atari(NOOP);
        let now = r.observation().to_vec();
        let moved = now[x] - before[x];
        if moved != 0.0 {
            assert_eq!(moved.signum(), now[dir], "skull moved {moved} with skull_dir {}", now[dir]);
        }
        turns += usize::from(now[dir] != before[dir]);
        before = now;
    }
    assert!(turns >= 2, "the skull turned {turns} times in 400 steps");
}

#[test]
fn every_expert_demo_gets_the_key_and_opens_a_door_without_dying() {
    let demos = expert::demonstrations(30, 7).unwrap();
    for d in &demos {
        let (reward, lives) = (d.column_index("reward").unwrap(), d.column_index("lives").unwrap());
        let rewards: Vec<f64> = (0..d.len()).map(|t| d.row(t)[reward]).filter(|&r| r != 0.0).collect();
        assert_eq!(rewards, [100.0, 300.0], "{}", d.source);
        assert!((0..d.len()).all(|t| d.row(t)[lives] == 5.0));
    }
    // Both doors are used.
    let doors: std::collections::BTreeSet<bool> = demos
        .iter()
        .map(|d| {
            let x = d.column_index("x").unwrap();
            d.row(d.len() - 1)[x] < 77.0
        })
        .collect();
    assert_eq!(doors.len(), 2);
}

#[test]
fn a_hundred_random_episodes_of_a_thousand_steps_score_nothing() {
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    let mut r = Room::new(RoomConfig { max_steps: 1000, ..RoomConfig::default() });
    for episode in 0..100 {
        r.reset(episode);
        let mut total = 0.0;
        for _ in 0..1000 {
            let step = r.step(&Action::Discrete(rng.gen_range(0..18))).unwrap();
            total += step.reward;
            if step.done() {
                break;
            }
        }
        assert_eq!(total, 0.0, "episode {episode}");
        assert!(r.observation_space().contains(r.observation()), "{:?}", r.observation());
    }
}

#[test]
fn same_seed_and_actions_give_the_same_trajectory_bit_for_bit() {
    let actions: Vec<usize> = {
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        (0..3000).map(|_| rng.gen_range(0..18)).collect()
    };
    let run = || {
        let mut r = Room::new(RoomConfig { noop_max: 30, ..RoomConfig::default() });
        r.reset(42);
        let mut bits = Vec::new();
        for &a in &actions {
            let step = r.step(&Action::Discrete(a)).unwrap();
            bits.extend(r.observation().iter().map(|v| v.to_bits()));
            bits.push(step.reward.to_bits());
            if step.done() {
                r.reset(43);
            }
        }
        bits
    };
    assert_eq!(run(), run());
}

#[test]
fn the_minimal_action_set_maps_to_atari_actions_and_rejects_others() {
    let mut r = Room::new(RoomConfig { actions: hsg::env::room::actions::ActionSet::Minimal, ..RoomConfig::default() });
    assert!(r.step(&Action::Discrete(8)).is_err());
    assert!(r.step(&Action::Continuous(vec![0.0])).is_err());
    r.step(&Action::Discrete(5)).unwrap(); // DOWN
    assert_eq!(r.state().mode, Mode::Climbing(0));
}

#[test]
fn end_on_life_loss_ends_the_episode_at_the_first_death() {
    let mut r = Room::new(RoomConfig { end_on_life_loss: true, ..RoomConfig::default() });
    let mut ended = false;
    for _ in 0..30 {
        if r.step_atari(RIGHT).terminated {
            ended = true;
            break;
        }
    }
    assert!(ended && r.state().lives == 5, "the walk off the start platform ends the episode");
}

/// The shipped demos are what `hsg demos --env room --n 10 --seed 1` writes: the expert reads
/// the room through the same `AgentView` the real game fills, and that must not move the room's.
#[test]
fn the_shipped_room_demos_are_what_the_expert_plays() {
    let dir = tempfile::tempdir().unwrap();
    for demo in expert::demonstrations(10, 1).unwrap() {
        let written = dir.path().join(&demo.source.file);
        demo.write(&written, None).unwrap();
        let shipped = std::path::Path::new("demos/room").join(&demo.source.file);
        assert!(std::fs::read(&written).unwrap() == std::fs::read(&shipped).unwrap(), "{} differs", shipped.display());
    }
}

/// `[room] task`: the same dynamics, another reward and end. The expert's demo opens the left or
/// the right door; under the other door's task that door pays nothing and ends nothing, and
/// `key_only` ends at the key.
#[test]
fn a_task_changes_only_what_pays_and_what_ends_the_episode() {
    use hsg::env::room::RoomTask;
    let demos = expert::demonstrations(10, 0).unwrap();
    let mut sides = std::collections::BTreeSet::new();
    for demo in &demos {
        let space = Room::new(RoomConfig::default()).action_space();
        let actions = hsg::env::recorded_actions(demo, &space).unwrap();
        let x = demo.column_index("x").unwrap();
        let left = demo.row(demo.len() - 1)[x] < 76.0;
        sides.insert(left);
        let play = |task: RoomTask| {
            let mut r = Room::new(RoomConfig { task, ..RoomConfig::default() });
            r.reset(0);
            let (mut total, mut trace, mut end) = (0.0, Vec::new(), None);
            for (t, a) in actions.iter().enumerate() {
                let s = r.step(a).unwrap();
                total += s.reward;
                trace.push(r.observation().to_vec());
                if s.done() {
                    end = Some((t, r.is_success(&s)));
                    break;
                }
            }
            (total, trace, end)
        };
        let (either, path, end) = play(RoomTask::EitherDoor);
        assert_eq!(either, 400.0);
        let (t_door, success) = end.unwrap();
        assert!(success);
        let (same, other) =
            if left { (RoomTask::LeftDoor, RoomTask::RightDoor) } else { (RoomTask::RightDoor, RoomTask::LeftDoor) };
        assert_eq!(play(same), (400.0, path.clone(), Some((t_door, true))));
        // The other door's task: the door still opens (the same trajectory), pays nothing, and
        // the episode goes on past it.
        let (paid, other_path, other_end) = play(other);
        assert_eq!(paid, 100.0);
        assert_eq!(other_path[..path.len()], path[..]);
        assert!(other_end.is_none_or(|(t, _)| t > t_door));
        // key_only: 100 and the end at the key.
        let (key, key_path, key_end) = play(RoomTask::KeyOnly);
        assert_eq!(key, 100.0);
        let (t_key, key_success) = key_end.unwrap();
        assert!(key_success && t_key < t_door && key_path[..] == path[..=t_key]);
    }
    assert_eq!(sides.len(), 2, "demos through both doors");
}

/// (x, y) after each of `actions` from the start.
fn path(actions: &[usize]) -> Vec<(f64, f64)> {
    from_state(RoomState::initial(), actions).iter().map(|s| (s.x, s.y)).collect()
}

/// Regression (issue 30, session 25; numbers from the real game): FIRE held on after a jump
/// lands does not jump again (the room jumped every 6 steps, 17 units from the game); released
/// and pressed again, it does; RIGHTFIRE held walks right.
#[test]
fn a_jump_needs_fire_pressed_not_held() {
    let held = path(&[FIRE; 20]);
    assert!(held[6..].iter().all(|&p| p == (77.0, 235.0)), "{held:?}");
    let again = path(&[vec![FIRE; 7], vec![NOOP], vec![FIRE]].concat());
    assert_eq!(again[8], (77.0, 244.0), "released, then pressed: a jump");
    let walk = path(&[vec![FIRE; 6], vec![RIGHTFIRE; 3]].concat());
    assert_eq!(walk[6..].iter().map(|p| p.0).collect::<Vec<_>>(), [81.0, 85.0, 89.0]);
}

/// Regression (issue 30, session 25): the feet reach the floor in the first frame of the
/// landing's step and the agent walks its other three (the room stood still for the step); on
/// the conveyor the belt also carries it its whole step (the game: RIGHT 1 on, LEFT 5 back).
#[test]
fn the_step_a_jump_lands_in_walks_its_last_three_frames() {
    let jump = [FIRE, NOOP, NOOP, NOOP, NOOP];
    assert_eq!(path(&[&jump[..], &[RIGHT]].concat())[5], (80.0, 235.0));
    assert_eq!(path(&[&jump[..], &[LEFT]].concat())[5], (74.0, 235.0));
    let on_belt = |a| path(&[vec![DOWN; 9], jump.to_vec(), vec![a]].concat())[14];
    assert_eq!([on_belt(RIGHT), on_belt(LEFT), on_belt(NOOP)], [(74.0, 192.0), (68.0, 192.0), (71.0, 192.0)]);
}

/// Regression (issue 30, session 25): the respawn takes two frames of its step and the action
/// the other two (the game: RIGHT 2 on, DOWN 10 down the ladder, FIRE a jump two frames in);
/// the room ignored the action.
#[test]
fn the_respawn_step_moves_two_frames() {
    let after = |a: usize| {
        let mut r = room();
        press_until(&mut r, LEFT, 30, dead);
        press_until(&mut r, NOOP, 30, |s| s.mode == Mode::Dying(1));
        r.step_atari(a);
        (r.state().x, r.state().y)
    };
    assert_eq!([after(RIGHT), after(DOWN), after(FIRE)], [(79.0, 235.0), (77.0, 225.0), (77.0, 238.0)]);
}

/// Regression (issue 30, session 25): the step the agent walks off a platform drops it 4 (two
/// frames of the fall), then 8 a step; the room dropped 8 at once.
#[test]
fn walking_off_an_edge_drops_four_then_eight() {
    let p = path(&[LEFT; 6]);
    let off = p.iter().position(|&(_, y)| y < 235.0).unwrap();
    assert_eq!((p[off].1, p[off + 1].1), (231.0, 223.0), "{p:?}");
}

/// Regression (issue 30, session 29; the game's jump latch, `ram[56]`): a death in a jump's
/// fall leaves the latch set through the respawn, so FIRE pressed in the respawn's step does
/// not jump (the room jumped); released there, the next FIRE jumps. After a walk-off death
/// FIRE in the respawn's step jumps (`the_respawn_step_moves_two_frames`).
#[test]
fn fire_at_the_respawn_after_a_jumps_fatal_fall_does_not_jump() {
    let respawn_then = |first: usize, second: usize| {
        let mut r = room();
        r.step_atari(LEFTFIRE); // into the left gap: a fatal fall to the conveyor
        press_until(&mut r, NOOP, 40, |s| s.mode == Mode::Dying(1));
        assert!(r.state().jump_latch, "the latch is frozen through the death");
        r.step_atari(first);
        let at_respawn = (r.state().x, r.state().y);
        r.step_atari(second);
        (at_respawn, (r.state().x, r.state().y))
    };
    assert_eq!(respawn_then(FIRE, NOOP), ((77.0, 235.0), (77.0, 235.0)), "FIRE at the respawn: no jump");
    assert_eq!(respawn_then(NOOP, FIRE).1, (77.0, 244.0), "released at the respawn, then FIRE: a jump");
}

/// The room from `state` after `actions`: the state after each.
fn from_state(state: RoomState, actions: &[usize]) -> Vec<RoomState> {
    let mut r = Room::with_state(RoomConfig::default(), state);
    actions
        .iter()
        .map(|&a| {
            r.step_atari(a);
            r.state().clone()
        })
        .collect()
}

/// Standing at (x, y), facing right.
fn standing_at(x: f64, y: f64) -> RoomState {
    let mut state = RoomState::initial();
    (state.x, state.y) = (x, y);
    state
}

/// On the middle ladder (x 77) at height `y`.
fn on_middle_ladder(y: f64) -> RoomState {
    let mut state = standing_at(77.0, y);
    state.mode = Mode::Climbing(0);
    state
}

/// Regression (issue 30, session 29; the game's random scripts 4, 62 and 191): an agent that
/// ends a step on a platform's end over a drop (the start platform's 63 and 89) stands there
/// for that step and falls at the next whatever it presses; the room let it stand, walk back and
/// jump. An end at a wall holds (the top left floor's 0).
#[test]
fn standing_on_an_end_over_a_drop_falls_at_the_next_step() {
    for x in [63.0, 89.0] {
        for a in [NOOP, RIGHT, LEFT, FIRE] {
            let s = &from_state(standing_at(x, TOP_FLOOR), &[a])[0];
            assert!(s.y < TOP_FLOOR && matches!(s.mode, Mode::Airborne(_)), "x {x}, action {a}: {s:?}");
        }
    }
    assert_eq!(
        from_state(standing_at(64.0, TOP_FLOOR), &[NOOP])[0].mode,
        Mode::Standing,
        "a unit in from the end holds"
    );
    assert_eq!(from_state(standing_at(0.0, TOP_FLOOR), &[NOOP])[0].mode, Mode::Standing, "an end at a wall holds");
}

/// Regression (issue 30, session 29; the game's random scripts 5, 14, 21 and these takes): the
/// middle ladder (77) is taken from 4 left of it to 5 right, frame by frame as the belt carries
/// the agent; the room took it from 3 either side at the step's start. DOWN at the top from 73
/// and 81 climbs, from 71 and 83 not; UP on the conveyor from 74 to 82 mounts in the step's
/// first frame (201), from 84 in its last (198), from 72 and 86 not.
#[test]
fn the_middle_ladder_is_taken_where_the_real_game_takes_it() {
    let climbing = |s: &RoomState| matches!(s.mode, Mode::Climbing(0));
    for (x, takes) in [(73.0, true), (81.0, true), (71.0, false), (83.0, false)] {
        let s = &from_state(standing_at(x, TOP_FLOOR), &[DOWN])[0];
        assert_eq!(climbing(s), takes, "DOWN at the top from {x}: {s:?}");
    }
    for (x, y) in [(74.0, Some(201.0)), (82.0, Some(201.0)), (84.0, Some(198.0)), (72.0, None), (86.0, None)] {
        let s = &from_state(standing_at(x, MIDDLE_FLOOR), &[UP])[0];
        assert_eq!(climbing(s).then_some(s.y), y, "UP on the conveyor from {x}: {s:?}");
    }
}

/// Regression (issue 30, session 29; the game's random scripts 26, 64 and 169): UP held in the
/// step a jump lands on the conveyor beside the middle ladder mounts it in the step's later
/// frames (the game: on the ladder at 200 at the step's end); the room stood on the belt.
#[test]
fn up_held_through_a_landing_beside_the_ladder_mounts_it() {
    let p = from_state(standing_at(75.0, MIDDLE_FLOOR), &[FIRE, UP, UP, UP, UP, UP]);
    let landed = p.iter().position(|s| !matches!(s.mode, Mode::Airborne(_))).unwrap();
    assert!(matches!(p[landed].mode, Mode::Climbing(0)), "{:?}", p[landed]);
    assert_eq!(p[landed].x, 77.0);
}

/// Regression (issue 30, session 29; the game's random scripts 82 and 180): FIRE with a
/// direction just under a ladder's top jumps off it (the game: LEFTFIRE at the middle ladder's
/// 233 is at 75, 241 a step later); the room stayed on the ladder. Session 32 (the 18 actions'
/// scripts, seed 11): from 4 under it too (RIGHTFIRE and DOWNRIGHTFIRE at 231), not from 6; FIRE
/// alone at 233 stays on the ladder.
#[test]
fn fire_just_under_a_ladders_top_jumps_off() {
    for y in [231.0, 233.0, 234.0] {
        let s = &from_state(on_middle_ladder(y), &[LEFTFIRE])[0];
        assert!(matches!(s.mode, Mode::Airborne(_)) && s.x < 77.0 && s.y > TOP_FLOOR, "from {y}: {s:?}");
    }
    assert!(matches!(from_state(on_middle_ladder(229.0), &[LEFTFIRE])[0].mode, Mode::Climbing(0)));
    assert!(matches!(from_state(on_middle_ladder(233.0), &[FIRE])[0].mode, Mode::Climbing(0)));
}

/// Regression (issue 30, session 29; the game's random scripts 44, 45, 75 and 108): the game's
/// agent stands on the conveyor up to 100 (the room's end was 98) and lands there up to 100,
/// not at 102.
#[test]
fn the_conveyor_holds_the_agent_up_to_100() {
    let s = &from_state(standing_at(100.0, MIDDLE_FLOOR), &[NOOP])[0];
    assert_eq!((s.x, s.y, s.mode), (98.0, MIDDLE_FLOOR, Mode::Standing));
    assert!(platform_at(101.0, MIDDLE_FLOOR).is_none());
}

/// Regression (issue 30, session 29; the game's random scripts 69, 87, 111 and 127): off the
/// start platform's end with the jump latch set (FIRE held on from the landing) the fall keeps
/// the jump's sideways 2 a step; with it clear the fall is straight (the walk-offs above).
#[test]
fn a_fall_off_the_top_floor_with_the_latch_set_keeps_the_jumps_direction() {
    let fall = |latched: bool| {
        let mut state = standing_at(89.0, TOP_FLOOR);
        (state.jump_latch, state.flight_dir) = (latched, 1.0);
        from_state(state, &[FIRE; 4]).iter().map(|s| s.x).collect::<Vec<_>>()
    };
    let latched = fall(true);
    assert!(latched.windows(2).skip(1).all(|w| w[1] - w[0] == 2.0), "{latched:?}");
    assert_eq!(fall(false)[1..], [89.0; 3]);
}

// Session 32's regressions (issue 30): each rule from a class of the game's random scripts the
// room strayed from (tests/ale_fidelity.rs: 9 of its 200, and 44 of 600 held out, before).

/// The walk is frame by frame: a frame that starts off the floor falls, one that only ends
/// there leaves the agent standing past the edge for the step (scripts 133, 147, 152, 156, 176:
/// the game's agent, LEFT on the conveyor from 61, stands at 55 and dies a step after the room's).
#[test]
fn a_walk_off_falls_from_the_first_frame_that_starts_off_the_floor() {
    let from_61 = from_state(standing_at(61.0, MIDDLE_FLOOR), &[LEFT, LEFT]);
    assert_eq!((from_61[0].x, from_61[0].y, from_61[0].mode), (55.0, MIDDLE_FLOOR, Mode::Standing));
    assert_eq!((from_61[1].x, from_61[1].y), (55.0, MIDDLE_FLOOR - 8.0));
    let from_58 = &from_state(standing_at(58.0, MIDDLE_FLOOR), &[LEFT])[0];
    assert!(matches!(from_58.mode, Mode::Airborne(_)) && (from_58.x, from_58.y) == (55.0, MIDDLE_FLOOR - 4.0));
    let right_end = &from_state(standing_at(99.0, MIDDLE_FLOOR), &[RIGHT])[0];
    assert!(matches!(right_end.mode, Mode::Airborne(_)) && (right_end.x, right_end.y) == (101.0, MIDDLE_FLOOR - 2.0));
    // A fall 8 a step from 190 lands at the bottom floor from 158, not at 150 (scripts 18, 44).
    let fall = from_state(standing_at(60.0, MIDDLE_FLOOR), &[LEFT; 7]);
    let ys: Vec<f64> = fall.iter().map(|s| s.y).collect();
    assert_eq!(ys, [190.0, 182.0, 174.0, 166.0, 158.0, BOTTOM_FLOOR, BOTTOM_FLOOR]);
    assert!(matches!(fall[5].mode, Mode::Dying(_)));
}

/// A landing on the conveyor's 100 with RIGHT held walks past its end and falls (script 135;
/// the room stopped the agent at 100).
#[test]
fn a_landing_at_the_conveyors_end_with_right_held_falls_past_it() {
    let jump = from_state(standing_at(82.0, MIDDLE_FLOOR), &[RIGHTFIRE; 7]);
    let at: Vec<(f64, f64)> = jump.iter().map(|s| (s.x, s.y)).collect();
    assert_eq!(at[4..], [(100.0, 195.0), (101.0, 190.0), (101.0, 182.0)], "{at:?}");
}

/// Off the middle ladder onto the belt the agent rides it from the frame it steps off (scripts 32
/// and the game's ladder probes: DOWN from 199 and 198 it stands 1 left of the ladder, from 197 2).
#[test]
fn stepping_off_the_ladder_onto_the_belt_rides_it_from_that_frame() {
    for (y, x) in [(199.0, 76.0), (197.0, 75.0), (198.0, 76.0)] {
        let s = &from_state(on_middle_ladder(y), &[DOWN])[0];
        assert_eq!((s.x, s.y, s.mode), (x, MIDDLE_FLOOR, Mode::Standing), "from {y}");
    }
}

/// The game's walls: the bottom floor's at 20 and 133, the middle floor's at 9 and 145 (script
/// 196 jumped into the right one at 145; the room let the agent on to 152), and the right
/// ledge holds the agent to 120.
#[test]
fn the_walls_stop_walks_and_jumps_where_the_games_do() {
    let walk = |x: f64, y: f64, a: usize| from_state(standing_at(x, y), &[a; 6]).last().unwrap().x;
    assert_eq!(walk(125.0, BOTTOM_FLOOR, RIGHT), 133.0);
    assert_eq!(walk(29.0, BOTTOM_FLOOR, LEFT), 20.0);
    assert_eq!(walk(135.0, MIDDLE_FLOOR, RIGHT), 145.0);
    assert_eq!(walk(21.0, MIDDLE_FLOOR, LEFT), 9.0);
    let jump = from_state(standing_at(131.0, MIDDLE_FLOOR), &[RIGHTFIRE; 7]);
    assert!(jump.iter().all(|s| s.x <= 145.0) && jump.last().unwrap().x == 145.0, "{jump:?}");
    let off_the_ledge = from_state(standing_at(123.0, MIDDLE_FLOOR), &[LEFT, LEFT]);
    assert_eq!((off_the_ledge[0].x, off_the_ledge[0].mode), (119.0, Mode::Standing));
    assert_eq!((off_the_ledge[1].x, off_the_ledge[1].y), (119.0, MIDDLE_FLOOR - 8.0));
}

/// A fall that will kill at its landing is the fall's death, not the skull's: the skull stays
/// (scripts 152, 176: the game's agent passed the skull 1 away at 152 and died of the fall at 148).
#[test]
fn a_fatal_fall_past_the_skull_is_the_falls_death() {
    let mut state = standing_at(56.0, MIDDLE_FLOOR);
    state.skull_x = 63.0; // rolling left, 4 from the agent when the fall reaches 152
    let fall = from_state(state, &[NOOP; 7]);
    let death = fall.iter().position(|s| matches!(s.mode, Mode::Dying(_))).expect("the fall kills");
    assert_eq!(fall[death].y, BOTTOM_FLOOR);
    assert!(!fall[death].skull_gone, "{:?}", fall[death]);
}

/// FIRE released in a step that starts at an end that falls does not clear the jump latch: the
/// agent is off the floor from the step's first frame (script 152: FIRE held at the respawn after
/// such a fall did not jump in the game).
#[test]
fn a_step_off_a_falling_end_keeps_the_jump_latch() {
    let mut state = standing_at(56.0, MIDDLE_FLOOR);
    state.jump_latch = true;
    let s = &from_state(state.clone(), &[LEFT])[0];
    assert!(matches!(s.mode, Mode::Airborne(_)) && s.jump_latch);
    state.x = 60.0;
    assert!(!from_state(state, &[NOOP])[0].jump_latch, "on the floor FIRE released clears it");
}

/// The rope: caught in a fall, FIRE at the next step neither jumps nor lets go (script 39);
/// DOWN above its end lets go there (the game: DOWN at 175 falls to 171, then 8 a step).
#[test]
fn the_rope_keeps_the_latch_of_a_catch_in_a_fall_and_lets_go_below_its_end() {
    let mut r = room();
    press_until(&mut r, DOWN, 20, |s| s.mode == Mode::Standing && s.y == 192.0);
    press_until(&mut r, RIGHT, 30, |s| s.x >= 88.0);
    r.step_atari(RIGHTFIRE);
    press_until(&mut r, NOOP, 15, |s| s.mode == Mode::Rope);
    r.step_atari(LEFTFIRE);
    assert_eq!(r.state().mode, Mode::Rope, "FIRE right after a catch in a fall");
    let mut hanging = standing_at(ROPE_X, 175.0);
    hanging.mode = Mode::Rope;
    let fall = from_state(hanging, &[DOWN, DOWN]);
    assert!(matches!(fall[0].mode, Mode::Airborne(_)) && fall[0].y == 171.0, "{:?}", fall[0]);
    assert_eq!(fall[1].y, 163.0);
}

/// Near a ladder's top LEFT or RIGHT steps off onto the floor (scripts 6, 10, 121, 170 held out:
/// the game's agent at the middle ladder's 231 and 233 is on the top floor at 80 a step later);
/// 6 under the top it stays on the ladder. UP at the conveyor's 73 takes the middle ladder in
/// its first frame, before the belt carries the agent out of reach (scripts 10, 103 held out).
#[test]
fn the_middle_ladder_is_left_and_taken_where_the_games_is() {
    for y in [231.0, 233.0] {
        for (a, x) in [(RIGHT, 80.0), (LEFT, 74.0)] {
            let s = &from_state(on_middle_ladder(y), &[a])[0];
            assert_eq!((s.x, s.y, s.mode), (x, TOP_FLOOR, Mode::Standing), "from {y}");
        }
    }
    assert_eq!(from_state(on_middle_ladder(229.0), &[RIGHT])[0].mode, Mode::Climbing(0));
    let up = &from_state(standing_at(73.0, MIDDLE_FLOOR), &[UP])[0];
    assert_eq!((up.x, up.y, up.mode), (77.0, MIDDLE_FLOOR + MOUNT_UP, Mode::Climbing(0)));
}

/// The diagonals (session 32; the 18 actions' scripts and the zero-shot runs in the game, whose
/// options first strayed at DOWNRIGHT on the start platform): standing, UP or DOWN with a
/// direction walks and takes no ladder; on a ladder mid-way or on the rope a direction holds the
/// agent still, UP or DOWN with it too; DOWNFIRE standing does not jump but is DOWN, the latch set.
#[test]
fn the_diagonals_do_what_the_games_do() {
    use hsg::env::room::actions::{DOWNFIRE, DOWNLEFT, DOWNRIGHT, UPRIGHT, UPRIGHTFIRE};
    let at_top = &from_state(standing_at(77.0, TOP_FLOOR), &[DOWNRIGHT])[0];
    assert_eq!((at_top.x, at_top.y, at_top.mode), (81.0, TOP_FLOOR, Mode::Standing));
    let on_belt = &from_state(standing_at(76.0, MIDDLE_FLOOR), &[UPRIGHT])[0];
    assert_eq!((on_belt.x, on_belt.mode), (78.0, Mode::Standing));
    for a in [UPRIGHT, DOWNLEFT, UPRIGHTFIRE] {
        let s = &from_state(on_middle_ladder(215.0), &[a])[0];
        assert_eq!((s.x, s.y, s.mode), (77.0, 215.0, Mode::Climbing(0)), "action {a}");
    }
    let mut hanging = standing_at(ROPE_X, 192.0);
    hanging.mode = Mode::Rope;
    assert_eq!(from_state(hanging, &[UPRIGHT])[0].y, 192.0);
    let down_fire = from_state(standing_at(77.0, TOP_FLOOR), &[DOWNFIRE]);
    assert!(matches!(down_fire[0].mode, Mode::Climbing(0)) && down_fire[0].jump_latch);
    let on_floor = &from_state(standing_at(121.0, BOTTOM_FLOOR), &[DOWNFIRE])[0];
    assert_eq!((on_floor.x, on_floor.y, on_floor.mode), (121.0, BOTTOM_FLOOR, Mode::Standing));
}
