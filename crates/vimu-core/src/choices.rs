//! Closed sets of named choices (a solver, a mode): one macro gives an enum its names, their
//! parse with an error that lists them, and `Display`, so a command line, a configuration
//! file and a manifest all spell a choice the same way.

#[doc(hidden)]
pub use serde;

/// `a`, `a or b`, `a, b or c`.
pub fn or_list(names: &[&str]) -> String {
    match names {
        [] => String::new(),
        [one] => (*one).to_string(),
        [rest @ .., last] => format!("{} or {last}", rest.join(", ")),
    }
}

/// `choices!(Type { Variant => "name" | "alias", ... })`: `Type::NAMES`, `Type::name`,
/// `FromStr` (the names and their aliases; the error lists the names), `Display`, serde as
/// the name (a configuration file's value), and with this crate's `clap` feature clap's
/// `ValueEnum` (a command line lists the names in its help).
#[macro_export]
macro_rules! choices {
    ($t:ty { $($v:ident => $name:literal $(| $alias:literal)*),+ $(,)? }) => {
        impl $t {
            /// The names a user writes, in order.
            pub const NAMES: &'static [&'static str] = &[$($name),+];

            /// The name a user writes for this choice.
            pub fn name(self) -> &'static str {
                match self {
                    $(Self::$v => $name),+
                }
            }
        }

        impl std::str::FromStr for $t {
            type Err = String;

            fn from_str(s: &str) -> Result<Self, String> {
                match s {
                    $($name $(| $alias)* => Ok(Self::$v),)+
                    _ => Err(format!("{s:?}: use {}", $crate::choices::or_list(Self::NAMES))),
                }
            }
        }

        impl std::fmt::Display for $t {
            fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
                f.write_str(self.name())
            }
        }

        impl $crate::choices::serde::Serialize for $t {
            fn serialize<S: $crate::choices::serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
                s.serialize_str(self.name())
            }
        }

        impl<'de> $crate::choices::serde::Deserialize<'de> for $t {
            fn deserialize<D: $crate::choices::serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
                let s = <String as $crate::choices::serde::Deserialize>::deserialize(d)?;
                s.parse().map_err(<D::Error as $crate::choices::serde::de::Error>::custom)
            }
        }

        $crate::__choices_value_enum!($t { $($v => $name $(| $alias)*),+ });
    };
}

// Chosen when this crate is built, so the callers' own features do not matter.
#[cfg(feature = "clap")]
#[doc(hidden)]
pub use clap;

#[cfg(feature = "clap")]
#[doc(hidden)]
#[macro_export]
macro_rules! __choices_value_enum {
    ($t:ty { $($v:ident => $name:literal $(| $alias:literal)*),+ }) => {
        impl $crate::choices::clap::ValueEnum for $t {
            fn value_variants<'a>() -> &'a [Self] {
                &[$(Self::$v),+]
            }

            fn to_possible_value(&self) -> Option<$crate::choices::clap::builder::PossibleValue> {
                Some(match self {
                    $(Self::$v => $crate::choices::clap::builder::PossibleValue::new($name)$(.alias($alias))*),+
                })
            }
        }
    };
}

#[cfg(not(feature = "clap"))]
#[doc(hidden)]
#[macro_export]
macro_rules! __choices_value_enum {
    ($($t:tt)*) => {};
}

#[cfg(test)]
mod tests {
    #[derive(Clone, Copy, Debug, PartialEq)]
    enum Mode {
        Fast,
        Exact,
    }
    crate::choices!(Mode { Fast => "fast" | "quick", Exact => "exact" });

    #[test]
    fn names_parse_back_aliases_parse_and_the_error_lists_the_names() {
        for m in [Mode::Fast, Mode::Exact] {
            assert_eq!(m.name().parse::<Mode>(), Ok(m));
            assert_eq!(m.to_string(), m.name());
        }
        assert_eq!("quick".parse::<Mode>(), Ok(Mode::Fast));
        assert_eq!(
            "slow".parse::<Mode>(),
            Err("\"slow\": use fast or exact".to_string())
        );
        assert_eq!(super::or_list(&["a", "b", "c"]), "a, b or c");
        assert_eq!(super::or_list(&["a"]), "a");
        #[derive(serde::Serialize, serde::Deserialize, Debug, PartialEq)]
        struct File {
            mode: Mode,
        }
        let f: File = toml::from_str("mode = \"quick\"").unwrap();
        assert_eq!(f, File { mode: Mode::Fast });
        assert_eq!(toml::to_string(&f).unwrap().trim(), "mode = \"fast\"");
        let e = toml::from_str::<File>("mode = \"slow\"").unwrap_err().to_string();
        assert!(e.contains("\"slow\": use fast or exact"), "{e}");
    }
}
