//! Scripted input for the viewer: timed key presses, clicks, drags, wheel turns and
//! resizes, fed through the same handlers as real input (for tests, demos and
//! measurements).
//!
//! One event per line (or per `;` in the inline form), `#` starts a comment:
//!
//! ```text
//! at 0.5 key space          # wall-clock seconds since the first frame was shown
//! at 1.0 key shift+right    # keys: a character, or space left right up down home end
//!                           #   esc pageup pagedown, optionally with shift+ / ctrl+
//! at 1.2 click 700 690      # left click at physical pixel (x, y) (the timeline, say)
//! at 1.5 drag right 640 360 700 330   # button press at the first point, release at the second
//! at 1.8 wheel 2 640 360    # wheel lines (positive zooms in), optionally at (x, y)
//! at 2.0 move 100 100       # move the cursor
//! at 2.1 resize 1024 600    # ask for a new inner size (physical pixels)
//! at 2.5 quit
//! at end quit               # when playback reaches the end of the run (replay end, or a
//!                           #   live run finished and shown to its last tick)
//! ```
//!
//! Times are wall-clock seconds since the first frame was presented (not frames: the
//! frame rate is what `--fps-report` measures). Events at the same time keep their order.
//! Every error names its line.

use super::input::{Key, KeyPress};

/// When a scripted event fires.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum When {
    /// Wall-clock seconds after the first frame was presented.
    AtS(f64),
    /// When playback reaches the end of the run.
    End,
}

/// A mouse button a script can press.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Button {
    /// The left button.
    Left,
    /// The right button (a drag with it pushes the Slider in a live run).
    Right,
}

/// What a scripted event does.
#[derive(Debug, Clone, PartialEq)]
pub enum Action {
    /// A key press.
    Key(KeyPress),
    /// Left press and release at a physical pixel.
    Click([f64; 2]),
    /// Press at the first physical pixel, move, release at the second.
    Drag(Button, [f64; 2], [f64; 2]),
    /// Wheel lines (positive: zoom in), at a physical pixel or at the cursor.
    Wheel(f64, Option<[f64; 2]>),
    /// Move the cursor to a physical pixel.
    Move([f64; 2]),
    /// Ask for a new inner size (physical px), width then height.
    Resize(u32, u32),
    /// Close the viewer.
    Quit,
}

/// One scripted event.
#[derive(Debug, Clone, PartialEq)]
pub struct Event {
    /// When it fires.
    pub when: When,
    /// What it does.
    pub action: Action,
    /// 1-based line (or `;`-separated item) it came from.
    pub line: usize,
}

/// A parsed script, timed events in time order (stable), end events in file order.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Script {
    /// The events, timed ones in time order, then the end ones.
    pub events: Vec<Event>,
}

/// A script line that could not be read.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("script line {line} `{text}`: {why}")]
pub struct ScriptError {
    /// 1-based line (or `;`-separated item).
    pub line: usize,
    /// The line as written.
    pub text: String,
    /// What is wrong with it.
    pub why: ScriptProblem,
}

/// What is wrong with a script line.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ScriptProblem {
    /// The line is not `at <seconds>|end <action>`.
    #[error(
        "expected `at <seconds>|end <action>` (actions: key, click, drag, wheel, move, resize, quit)"
    )]
    Syntax,
    /// The time is not a number; the word.
    #[error("`{0}` is not a time in seconds")]
    NotATime(String),
    /// The time is negative or not finite.
    #[error("time {0} must be finite and not negative")]
    BadTime(f64),
    /// An argument is missing; which.
    #[error("missing {0}")]
    Missing(String),
    /// An argument is not a number.
    #[error("`{word}` is not a number ({what})")]
    NotANumber {
        /// The word.
        word: String,
        /// Which argument.
        what: String,
    },
    /// An argument is not finite.
    #[error("{what} {value} is not finite")]
    NotFinite {
        /// Which argument.
        what: String,
        /// Its value.
        value: f64,
    },
    /// A word after the action's arguments.
    #[error("unexpected `{0}`")]
    Unexpected(String),
    /// A drag button is neither `left` nor `right`.
    #[error("drag button `{0}` must be left or right")]
    DragButton(String),
    /// A resize is outside 16 to 8192 px.
    #[error("resize {w}x{h}: 16 to 8192 pixels each")]
    ResizeRange {
        /// Width asked (px).
        w: f64,
        /// Height asked (px).
        h: f64,
    },
    /// The action is not one the script knows.
    #[error("unknown action `{0}` (key, click, drag, wheel, move, resize, quit)")]
    UnknownAction(String),
    /// The key is not one the script knows.
    #[error("unknown key `{0}`")]
    UnknownKey(String),
}

/// A `--script` argument that could not be used.
#[derive(Debug, thiserror::Error)]
pub enum ScriptArgError {
    /// The script file cannot be read.
    #[error("cannot read script {}: {source}", path.display())]
    Read {
        /// The file.
        path: std::path::PathBuf,
        /// The I/O error.
        #[source]
        source: std::io::Error,
    },
    /// A line of the script file is wrong.
    #[error("{}: {source}", path.display())]
    File {
        /// The file.
        path: std::path::PathBuf,
        /// The line and what is wrong.
        #[source]
        source: ScriptError,
    },
    /// An item of an inline `--script` is wrong.
    #[error("--script: {0}")]
    Inline(#[source] ScriptError),
}

impl Script {
    /// Parses script text: lines, or `;`-separated items on one line.
    pub fn parse(text: &str) -> Result<Self, ScriptError> {
        let mut events = Vec::new();
        let items: Vec<&str> = if text.contains('\n') {
            text.lines().collect()
        } else {
            text.split(';').collect()
        };
        for (i, raw) in items.iter().enumerate() {
            let line = i + 1;
            let body = raw.split('#').next().unwrap_or("").trim();
            if body.is_empty() {
                continue;
            }
            let err = |why: ScriptProblem| ScriptError {
                line,
                text: body.to_string(),
                why,
            };
            let words: Vec<&str> = body.split_whitespace().collect();
            if words[0] != "at" || words.len() < 3 {
                return Err(err(ScriptProblem::Syntax));
            }
            let when = if words[1] == "end" {
                When::End
            } else {
                let t: f64 = words[1]
                    .parse()
                    .map_err(|_| err(ScriptProblem::NotATime(words[1].to_string())))?;
                if !(t.is_finite() && t >= 0.0) {
                    return Err(err(ScriptProblem::BadTime(t)));
                }
                When::AtS(t)
            };
            let action = parse_action(&words[2..]).map_err(err)?;
            events.push(Event { when, action, line });
        }
        // Stable: events at the same time keep their order; end events go last.
        events.sort_by(|a, b| match (a.when, b.when) {
            (When::AtS(x), When::AtS(y)) => x.total_cmp(&y),
            (When::AtS(_), When::End) => std::cmp::Ordering::Less,
            (When::End, When::AtS(_)) => std::cmp::Ordering::Greater,
            (When::End, When::End) => std::cmp::Ordering::Equal,
        });
        Ok(Script { events })
    }

    /// A script from `--script`: the contents of the file if the argument names one,
    /// otherwise the argument itself as script text.
    pub fn from_arg(arg: &str) -> Result<Self, ScriptArgError> {
        let path = std::path::Path::new(arg);
        if path.is_file() {
            let text = std::fs::read_to_string(path).map_err(|source| ScriptArgError::Read {
                path: path.to_path_buf(),
                source,
            })?;
            Self::parse(&text).map_err(|source| ScriptArgError::File {
                path: path.to_path_buf(),
                source,
            })
        } else {
            Self::parse(arg).map_err(ScriptArgError::Inline)
        }
    }
}

fn num(w: Option<&&str>, what: &str) -> Result<f64, ScriptProblem> {
    let w = w.ok_or_else(|| ScriptProblem::Missing(what.to_string()))?;
    let v: f64 = w.parse().map_err(|_| ScriptProblem::NotANumber {
        word: w.to_string(),
        what: what.to_string(),
    })?;
    if v.is_finite() {
        Ok(v)
    } else {
        Err(ScriptProblem::NotFinite {
            what: what.to_string(),
            value: v,
        })
    }
}

fn point(words: &[&str], at: usize, what: &str) -> Result<[f64; 2], ScriptProblem> {
    Ok([
        num(words.get(at), &format!("{what} x"))?,
        num(words.get(at + 1), &format!("{what} y"))?,
    ])
}

fn no_more(words: &[&str], n: usize) -> Result<(), ScriptProblem> {
    if words.len() > n {
        Err(ScriptProblem::Unexpected(words[n..].join(" ")))
    } else {
        Ok(())
    }
}

fn parse_action(words: &[&str]) -> Result<Action, ScriptProblem> {
    match words[0] {
        "key" => {
            let spec = words
                .get(1)
                .ok_or_else(|| ScriptProblem::Missing("key name".into()))?;
            no_more(words, 2)?;
            parse_key(spec).map(Action::Key)
        }
        "click" => {
            no_more(words, 3)?;
            Ok(Action::Click(point(words, 1, "click")?))
        }
        "drag" => {
            let button = match words.get(1).copied() {
                Some("left") => Button::Left,
                Some("right") => Button::Right,
                other => {
                    return Err(ScriptProblem::DragButton(other.unwrap_or("").to_string()));
                }
            };
            no_more(words, 6)?;
            Ok(Action::Drag(
                button,
                point(words, 2, "drag start")?,
                point(words, 4, "drag end")?,
            ))
        }
        "wheel" => {
            let lines = num(words.get(1), "wheel lines")?;
            let at = if words.len() > 2 {
                no_more(words, 4)?;
                Some(point(words, 2, "wheel")?)
            } else {
                None
            };
            Ok(Action::Wheel(lines, at))
        }
        "move" => {
            no_more(words, 3)?;
            Ok(Action::Move(point(words, 1, "move")?))
        }
        "resize" => {
            no_more(words, 3)?;
            let w = num(words.get(1), "width")?;
            let h = num(words.get(2), "height")?;
            if !(16.0..=8192.0).contains(&w) || !(16.0..=8192.0).contains(&h) {
                return Err(ScriptProblem::ResizeRange { w, h });
            }
            Ok(Action::Resize(w as u32, h as u32))
        }
        "quit" => {
            no_more(words, 1)?;
            Ok(Action::Quit)
        }
        other => Err(ScriptProblem::UnknownAction(other.to_string())),
    }
}

/// `shift+left`, `space`, `s`, `S`, `ctrl+q`, ...
pub fn parse_key(spec: &str) -> Result<KeyPress, ScriptProblem> {
    let mut shift = false;
    let mut ctrl = false;
    let mut rest = spec;
    loop {
        if let Some(r) = rest.strip_prefix("shift+") {
            shift = true;
            rest = r;
        } else if let Some(r) = rest.strip_prefix("ctrl+") {
            ctrl = true;
            rest = r;
        } else {
            break;
        }
    }
    let key = match rest {
        "space" => Key::Space,
        "left" => Key::Left,
        "right" => Key::Right,
        "up" => Key::Up,
        "down" => Key::Down,
        "home" => Key::Home,
        "end" => Key::End,
        "esc" | "escape" => Key::Escape,
        "pageup" => Key::PageUp,
        "pagedown" => Key::PageDown,
        "plus" => Key::Char('+'),
        "minus" => Key::Char('-'),
        s if s.chars().count() == 1 => {
            let c = s.chars().next().expect("one char");
            // A shifted letter is its capital, as a keyboard gives it.
            Key::Char(if shift { c.to_ascii_uppercase() } else { c })
        }
        other => return Err(ScriptProblem::UnknownKey(other.to_string())),
    };
    if matches!(key, Key::Char(c) if c.is_ascii_uppercase()) {
        shift = true;
    }
    Ok(KeyPress { key, shift, ctrl })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_lines_and_inline_items_in_time_order() {
        let s = Script::parse(
            "# a test\nat 1.0 key s\nat 0.5 key space   # pause\n\nat end quit\nat 2 drag right 1 2 3 4\nat 1.0 wheel -1",
        )
        .unwrap();
        let whens: Vec<When> = s.events.iter().map(|e| e.when).collect();
        assert_eq!(
            whens,
            [
                When::AtS(0.5),
                When::AtS(1.0),
                When::AtS(1.0),
                When::AtS(2.0),
                When::End
            ]
        );
        assert_eq!(s.events[1].line, 2, "same time keeps file order");
        assert_eq!(s.events[2].action, Action::Wheel(-1.0, None));
        assert_eq!(
            s.events[3].action,
            Action::Drag(Button::Right, [1.0, 2.0], [3.0, 4.0])
        );
        let inline = Script::parse("at 0.5 key space; at 1 key shift+left; at 2 quit").unwrap();
        assert_eq!(inline.events.len(), 3);
        assert_eq!(
            inline.events[1].action,
            Action::Key(KeyPress {
                key: Key::Left,
                shift: true,
                ctrl: false
            })
        );
    }

    #[test]
    fn shifted_letters_are_capitals() {
        assert_eq!(parse_key("shift+s").unwrap().key, Key::Char('S'));
        let k = parse_key("S").unwrap();
        assert!(k.shift && k.key == Key::Char('S'));
        assert_eq!(parse_key("plus").unwrap().key, Key::Char('+'));
    }

    #[test]
    fn errors_name_the_line() {
        let e = Script::parse("at 1 key s\nat x key s").unwrap_err();
        assert_eq!(e.line, 2);
        assert!(e.to_string().contains("not a time"), "{e}");
        let e = Script::parse("at 1 jump").unwrap_err();
        assert!(e.to_string().contains("unknown action"), "{e}");
        let e = Script::parse("at -1 quit").unwrap_err();
        assert!(e.to_string().contains("not negative"), "{e}");
        let e = Script::parse("at 1 key nosuchkey").unwrap_err();
        assert!(e.to_string().contains("unknown key"), "{e}");
        let e = Script::parse("at 1 quit now").unwrap_err();
        assert!(e.to_string().contains("unexpected"), "{e}");
        assert!(Script::parse("key s").is_err());
    }
}
