//! Fuzzes the robot's side of the command link (`station::RobotWatchdog::datagram`, what
//! `teleop send --cmd-listen` obeys) with untrusted datagrams: any input must be obeyed or
//! refused, never a panic, and what is obeyed must keep the rules (finite velocities, `seq`
//! rising, a stop at zero velocity, every datagram counted once).
#![no_main]

use std::time::Duration;

use libfuzzer_sys::fuzz_target;
use wavegate::station::RobotWatchdog;
use wavegate::station::command::CommandDatagram;

fuzz_target!(|data: &[u8]| {
    let Ok(mut robot) = RobotWatchdog::new(Duration::from_millis(300)) else {
        return;
    };
    // The first bytes split the input into datagrams: a u16 length, then a u8 of
    // milliseconds since the previous one (to run the watchdog), then the bytes.
    let (mut now, mut last_seq, mut rest) = (Duration::ZERO, None, data);
    while rest.len() >= 3 {
        let len = usize::from(u16::from_be_bytes([rest[0], rest[1]])).min(rest.len() - 3);
        now += Duration::from_millis(u64::from(rest[2]));
        if let Some(stop) = robot.tick(now) {
            assert!(stop.stop && stop.linear == 0.0 && stop.angular == 0.0);
        }
        let datagram = &rest[3..3 + len];
        if let Ok(command) = robot.datagram(datagram, now) {
            assert!(command.linear.is_finite() && command.angular.is_finite());
            assert!(last_seq.is_none_or(|last| command.seq > last));
            last_seq = Some(command.seq);
            if command.stop {
                assert!(command.linear == 0.0 && command.angular == 0.0);
            }
            // What was obeyed reads back the same through a fresh robot.
            let again = serde_json::to_vec(&command).expect("serialise a command");
            if again.len() <= wavegate::station::MAX_COMMAND_BYTES {
                let mut fresh = RobotWatchdog::new(Duration::from_millis(300)).expect("a robot");
                // The same command, `time` to within a few ulps: serde_json's default
                // float parser may read it that far off (0.15000000004000005 came back
                // ...003), harmless for a time stamp the robot only prints.
                let read = fresh.datagram(&again, now).ok();
                if let Some(c) = read {
                    let ulps = 8.0 * f64::EPSILON * command.time.abs().max(1.0);
                    assert!(
                        (c.time - command.time).abs() <= ulps,
                        "{c:?} vs {command:?}"
                    );
                }
                let read = read.map(|c| CommandDatagram {
                    time: command.time,
                    ..c
                });
                assert_eq!(read, Some(command));
                let back = fresh.counts();
                assert_eq!(back.drives + back.stops, 1);
            }
        }
        rest = &rest[3 + len..];
    }
    let c = robot.counts();
    assert_eq!(c.datagrams, c.drives + c.stops + c.refused.total());
});
