//! Keys and what they do: the one table the key handler and the help overlay share.

/// A key as the viewer sees it (from winit or from a script).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Key {
    /// A character key as typed (`S` with shift held).
    Char(char),
    /// The space bar.
    Space,
    /// The left arrow key.
    Left,
    /// The right arrow key.
    Right,
    /// The up arrow key.
    Up,
    /// The down arrow key.
    Down,
    /// Home.
    Home,
    /// End.
    End,
    /// Escape.
    Escape,
    /// Page Up.
    PageUp,
    /// Page Down.
    PageDown,
}

/// A key press with the modifiers that matter here.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct KeyPress {
    /// The key.
    pub key: Key,
    /// Shift was held.
    pub shift: bool,
    /// Control was held.
    pub ctrl: bool,
}

/// What the viewer can be told to do.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Command {
    /// Play or pause (space).
    TogglePlay,
    /// One control tick (one log row) forward / back.
    StepForward,
    /// One control tick back.
    StepBack,
    /// One second forward / back.
    JumpForward,
    /// One second back.
    JumpBack,
    /// To the first row (Home).
    ToStart,
    /// To the last row (End).
    ToEnd,
    /// The next faster playback speed (up, `+`).
    Faster,
    /// The next slower playback speed (down, `-`).
    Slower,
    /// Playback at 1x (`0`).
    RealTime,
    /// A new live run, or a replay back to its start (`r`).
    Restart,
    /// Show or hide the trail (`t`).
    ToggleTrail,
    /// Show or hide the bound circles (`b`).
    ToggleBounds,
    /// Show or hide the thruster plumes (`p`).
    TogglePlumes,
    /// Show or hide the table grid (`g`).
    ToggleGrid,
    /// Show or hide the HUD and legend (`u`).
    ToggleHud,
    /// Show or hide the help panel (`h`).
    ToggleHelp,
    /// Follow the Slider, or stop following it (`f`).
    ToggleFollow,
    /// Back to the whole table in view (`c`).
    FitCamera,
    /// Zoom in (Page Up).
    ZoomIn,
    /// Zoom out (Page Down).
    ZoomOut,
    /// PNG of the window as seen (`clean: false`) or of the frame alone, without the
    /// viewer's timeline, help and status (`clean: true`).
    Screenshot {
        /// The frame alone (`S`) rather than the window as seen (`s`).
        clean: bool,
    },
    /// Live runs: attach the payload (0-based) if it is off, detach it if it is on.
    TogglePayload(usize),
    /// Live runs: open the docking latch holding a free payload (`l`).
    ReleaseLatch,
    /// Close the viewer (`q`, Escape, Ctrl+Q, Ctrl+W).
    Quit,
}

/// The command of a key press, if any.
pub fn command_for(k: KeyPress) -> Option<Command> {
    use Command as C;
    // Ctrl combinations: only the usual quit keys; the rest is left alone.
    if k.ctrl {
        return match k.key {
            Key::Char('q' | 'Q' | 'w' | 'W') => Some(C::Quit),
            _ => None,
        };
    }
    Some(match k.key {
        Key::Space => C::TogglePlay,
        Key::Right if k.shift => C::JumpForward,
        Key::Left if k.shift => C::JumpBack,
        Key::Right => C::StepForward,
        Key::Left => C::StepBack,
        Key::Up => C::Faster,
        Key::Down => C::Slower,
        Key::Home => C::ToStart,
        Key::End => C::ToEnd,
        Key::PageUp => C::ZoomIn,
        Key::PageDown => C::ZoomOut,
        Key::Escape => C::Quit,
        Key::Char(c) => match c {
            'q' | 'Q' => C::Quit,
            'h' | 'H' | '?' => C::ToggleHelp,
            '+' | '=' | ']' => C::Faster,
            '-' | '_' | '[' => C::Slower,
            '0' => C::RealTime,
            'r' | 'R' => C::Restart,
            't' | 'T' => C::ToggleTrail,
            'b' | 'B' => C::ToggleBounds,
            'p' | 'P' => C::TogglePlumes,
            'g' | 'G' => C::ToggleGrid,
            'u' | 'U' => C::ToggleHud,
            'f' | 'F' => C::ToggleFollow,
            'l' | 'L' => C::ReleaseLatch,
            'c' | 'C' => C::FitCamera,
            's' if !k.shift => C::Screenshot { clean: false },
            's' | 'S' => C::Screenshot { clean: true },
            '1'..='9' => C::TogglePayload(c as usize - '1' as usize),
            _ => return None,
        },
    })
}

/// The help overlay: `(keys, what they do)`, in the order shown.
pub const HELP: &[(&str, &str)] = &[
    ("space", "play / pause"),
    ("left right", "step 1 tick (paused)"),
    ("shift+l/r", "1 s back / forward"),
    ("home end", "start / end"),
    ("up dn + -", "speed 0.1x .. 50x"),
    ("0", "real time (1x)"),
    ("bar", "click / drag: scrub"),
    ("r", "restart"),
    ("t  b", "trail, bounds"),
    ("p  g  u", "plumes, grid, HUD"),
    ("wheel pgup", "zoom (pgdn out)"),
    ("left drag", "pan"),
    ("f  c", "follow, fit table"),
    ("s  S", "screenshot, frame only"),
    ("1 2 ..", "live: payload on/off"),
    ("right drag", "live: push Slider/payload"),
    ("l", "live: release the latch"),
    ("h", "this help"),
    ("q esc", "quit"),
];

#[cfg(test)]
mod tests {
    use super::*;

    fn k(key: Key) -> KeyPress {
        KeyPress {
            key,
            shift: false,
            ctrl: false,
        }
    }

    #[test]
    fn each_documented_key_gives_its_command() {
        assert_eq!(command_for(k(Key::Space)), Some(Command::TogglePlay));
        assert_eq!(command_for(k(Key::Right)), Some(Command::StepForward));
        assert_eq!(command_for(k(Key::Left)), Some(Command::StepBack));
        assert_eq!(
            command_for(k(Key::Char('s'))),
            Some(Command::Screenshot { clean: false })
        );
        assert_eq!(
            command_for(KeyPress {
                key: Key::Char('S'),
                shift: true,
                ctrl: false
            }),
            Some(Command::Screenshot { clean: true })
        );
        assert_eq!(command_for(k(Key::Char('q'))), Some(Command::Quit));
        assert_eq!(command_for(k(Key::Escape)), Some(Command::Quit));
        assert_eq!(
            command_for(k(Key::Char('1'))),
            Some(Command::TogglePayload(0))
        );
        assert_eq!(
            command_for(k(Key::Char('2'))),
            Some(Command::TogglePayload(1))
        );
        assert_eq!(command_for(k(Key::Char('h'))), Some(Command::ToggleHelp));
        assert_eq!(command_for(k(Key::Char('f'))), Some(Command::ToggleFollow));
        assert_eq!(command_for(k(Key::Char('l'))), Some(Command::ReleaseLatch));
        for (c, cmd) in [
            ('t', Command::ToggleTrail),
            ('b', Command::ToggleBounds),
            ('p', Command::TogglePlumes),
            ('g', Command::ToggleGrid),
            ('u', Command::ToggleHud),
        ] {
            assert_eq!(command_for(k(Key::Char(c))), Some(cmd));
        }
        assert_eq!(command_for(k(Key::Char('x'))), None);
        let ctrl = |c| KeyPress {
            key: Key::Char(c),
            shift: false,
            ctrl: true,
        };
        assert_eq!(command_for(ctrl('q')), Some(Command::Quit));
        assert_eq!(command_for(ctrl('c')), None, "ctrl+c is not `fit camera`");
    }
}
