//! The `registry!` macro of `spec.rs`: from one line per controller, `Name(Config)`, the enum
//! `LawConfig`, its `KINDS`, the `From` impls, the dispatch to each config's `ControllerConfig`
//! methods and the variant reader of the scenario form (`form.rs`).

/// Declares the controllers: one line each, `Name(Config)` (docs, and optionally `#[cfg(...)]`,
/// before it); the rest is generated.
macro_rules! registry {
    ($( $(#[doc = $doc:literal])* $(#[cfg($c:meta)])? $name:ident($config:ty) ),* $(,)?) => {
        /// A controller's law and its parameters: one variant per controller, holding its config.
        #[derive(Clone, Debug, PartialEq)]
        pub enum LawConfig { $( $(#[doc = $doc])* $(#[cfg($c)])? $name($config), )* }

        $($(#[cfg($c)])?
        impl From<$config> for LawConfig {
            fn from(c: $config) -> LawConfig { LawConfig::$name(c) }
        }
        $(#[cfg($c)])?
        impl From<$config> for ControllerSpec {
            fn from(c: $config) -> ControllerSpec { ControllerSpec::new(LawConfig::$name(c)) }
        })*

        /// The variant names, as a scenario writes them.
        #[derive(Deserialize)]
        enum Kind { $($(#[cfg($c)])? $name),* }

        impl LawConfig {
            /// Every controller's name, as a scenario writes it, in declaration order.
            pub const KINDS: &'static [&'static str] = &[$($(#[cfg($c)])? stringify!($name)),*];

            /// This controller's name, as a scenario writes it.
            pub fn kind(&self) -> &'static str {
                match self { $($(#[cfg($c)])? LawConfig::$name(_) => stringify!($name)),* }
            }

            /// What the law reads and commands.
            pub fn needs(&self) -> Needs {
                match self { $($(#[cfg($c)])? LawConfig::$name(c) => c.needs()),* }
            }

            /// The two-time-scale poles, where the law places them ([`ControllerConfig::slow_fast_poles`]).
            pub fn slow_fast_poles(&self) -> Option<(crate::poles::Pole, crate::poles::Pole)> {
                match self { $($(#[cfg($c)])? LawConfig::$name(c) => c.slow_fast_poles()),* }
            }

            /// Checks every field (see [`ControllerConfig::validate`]).
            pub fn validate(&self, model: &Model, T: f64, ik_seed: &[f64]) -> Result<(), ControlError> {
                match self { $($(#[cfg($c)])? LawConfig::$name(c) => c.validate(model, T, ik_seed)),* }
            }

            /// The law's name in reports: its config's variant name, or the kind in snake_case.
            pub fn name(&self, model: &Model) -> alloc::borrow::Cow<'static, str> {
                let (variant, kind) = match self {
                    $($(#[cfg($c)])? LawConfig::$name(c) => (c.variant_name(model), stringify!($name))),*
                };
                variant.map_or_else(|| snake_case(kind).into(), alloc::borrow::Cow::Borrowed)
            }

            /// Builds the law and gives it its name and the period `T` ([`crate::Built`]).
            fn build_in(&self, model: &Model, T: f64, ik_seed: &[f64], p: Precision)
                -> Result<Box<dyn Controller>, ControlError> {
                let law = match self { $($(#[cfg($c)])? LawConfig::$name(c) => c.build(model, T, ik_seed, p)?),* };
                Ok(Box::new(crate::Built::boxed(law, self.name(model), T)))
            }

            fn serialize_with<S: Serializer>(&self, common: &form::Common, s: S) -> Result<S::Ok, S::Error> {
                match self {
                    $($(#[cfg($c)])? LawConfig::$name(c) => {
                        form::serialize(c, Kind::$name as u32, stringify!($name), common, s)
                    })*
                }
            }
        }

        fn read_variant<'de, A: EnumAccess<'de>>(data: A) -> Result<ControllerSpec, A::Error> {
            let (kind, variant) = data.variant::<Kind>()?;
            let (law, c) = match kind {
                $($(#[cfg($c)])? Kind::$name => {
                    let (config, c) = form::struct_variant::<$config, _>(variant)?;
                    (LawConfig::$name(config), c)
                })*
            };
            Ok(ControllerSpec { law, precision: c.precision, ik_seed: c.ik_seed })
        }
    };
}

pub(super) use registry;
