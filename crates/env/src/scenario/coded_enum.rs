//! A macro for enums that mirror a WOMD protobuf enum: variant `i` has wire
//! value `i` and a snake-case name.

/// Declares an enum whose variants are numbered 0.. in order (their WOMD wire
/// values) and named in snake case, with `ALL`, `to_womd`, `from_womd`,
/// `as_str` and `from_name`.
macro_rules! coded_enum {
    (
        $(#[$meta:meta])*
        pub enum $name:ident {
            $( $(#[$vmeta:meta])* $variant:ident = $str:literal, )+
        }
    ) => {
        $(#[$meta])*
        #[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
        pub enum $name {
            $( $(#[$vmeta])* $variant, )+
        }

        impl $name {
            /// All variants, indexed by their WOMD wire value.
            pub const ALL: &'static [$name] = &[$($name::$variant),+];

            /// The WOMD wire value.
            pub fn to_womd(self) -> i32 {
                self as i32
            }

            /// From the WOMD wire value; `None` when out of range.
            pub fn from_womd(value: i32) -> Option<Self> {
                usize::try_from(value).ok().and_then(|i| Self::ALL.get(i).copied())
            }

            /// Snake-case name.
            pub fn as_str(self) -> &'static str {
                match self {
                    $( $name::$variant => $str, )+
                }
            }

            /// Parses [`Self::as_str`]'s names.
            pub fn from_name(name: &str) -> Option<Self> {
                Self::ALL.iter().copied().find(|v| v.as_str() == name)
            }
        }

        impl std::fmt::Display for $name {
            fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
                f.write_str(self.as_str())
            }
        }
    };
}

pub(crate) use coded_enum;
