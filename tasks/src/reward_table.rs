//! A task's reward terms, declared once: name, default scale and raw value side by side.
//!
//! Playground's tasks keep a table of reward scales with each term a small named function; the
//! Go1 tasks had four lists coupled by position instead (names, scale fields, defaults, values).
//! [`reward_table!`] writes those four from one table, in one order, so a term cannot be added
//! to one list and missed in another.

/// Declares a task's reward terms from one table: `Scales, ctx: Context;` and then one row a
/// term, `/// doc` `name = default_scale => raw value`, the raw value an expression of the
/// step's context `ctx`. It defines, in the calling module:
/// - the struct `Scales`, the task's table of scales in its config (serde, a field per term,
///   unknown keys refused, missing ones at their defaults);
/// - `TERMS`, the names in table order (the `reward/<term>` columns of the logs) and `N_TERMS`;
/// - `Scales::table`, the scales in that order;
/// - `raw_terms_of(&$Ctx)`, the raw values in that order.
macro_rules! reward_table {
    ($Scales:ident, $ctx:ident: $Ctx:ty; $( $(#[$doc:meta])* $name:ident = $scale:expr => $raw:expr ),+ $(,)?) => {
        /// The reward scales, in the order of [`TERMS`].
        #[derive(Debug, Clone, serde::Serialize, serde::Deserialize, PartialEq)]
        #[serde(deny_unknown_fields, default)]
        pub struct $Scales {
            $( $(#[$doc])* pub $name: f64, )+
        }

        impl Default for $Scales {
            fn default() -> Self {
                Self { $( $name: $scale, )+ }
            }
        }

        /// The reward terms, in the order of the scales' `table` and of `reward/<term>` in logs.
        pub const TERMS: &[&str] = &[ $( stringify!($name), )+ ];
        pub const N_TERMS: usize = TERMS.len();

        impl $Scales {
            /// The scales in [`TERMS`] order.
            pub fn table(&self) -> [f64; N_TERMS] {
                [ $( self.$name, )+ ]
            }
        }

        /// The raw terms (before scales) in [`TERMS`] order.
        fn raw_terms_of($ctx: &$Ctx) -> [f64; N_TERMS] {
            [ $( $raw, )+ ]
        }
    };
}
pub(crate) use reward_table;

#[cfg(test)]
mod tests {
    struct Ctx {
        speed: f64,
        fell: bool,
    }

    reward_table! { RewardScales, c: Ctx;
        /// The speed.
        speed = 2.0 => c.speed,
        fall = -10.0 => c.fell as u8 as f64,
    }

    #[test]
    fn one_row_gives_name_scale_and_value_in_the_same_place() {
        assert_eq!(TERMS, ["speed", "fall"]);
        assert_eq!(N_TERMS, 2);
        assert_eq!(RewardScales::default().table(), [2.0, -10.0]);
        assert_eq!(raw_terms_of(&Ctx { speed: 0.5, fell: true }), [0.5, 1.0]);
        let scales: RewardScales = toml::from_str("fall = -1.0").unwrap();
        assert_eq!(scales.table(), [2.0, -1.0]);
        let err = toml::from_str::<RewardScales>("falls = -1.0").unwrap_err().to_string();
        assert!(err.contains("unknown field `falls`"), "{err}");
    }
}
