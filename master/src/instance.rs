//! What the FMI 2 [`Instance`](crate::fmi2::Instance) and the FMI 3
//! [`Instance3`](crate::fmi3::Instance3) share, written once: the configuration, the type and
//! `instantiate`, the status check, access by name, the FMU state calls, and the calls whose C
//! signature is the same in both versions.
//! The macros expand in each version's module with its types and function names (the names
//! its errors carry); the foreign calls themselves are [`crate::ffi`]'s.

use std::ffi::CString;

use crate::description::{BaseType, ModelDescription};
use crate::error::{Error, Result};

pub(crate) fn cstring(what: &'static str, s: &str) -> Result<CString> {
    CString::new(s).map_err(|source| Error::Nul { what, source })
}

/// The value reference of the variable `name` of `md`, checked to be of base type `ty` (an
/// Enumeration counts as an Integer if `enum_as_integer`, as in FMI 2).
pub(crate) fn vr(md: Option<&ModelDescription>, name: &str, ty: BaseType, enum_as_integer: bool) -> Result<u32> {
    let v = md.and_then(|md| md.variable(name)).ok_or_else(|| Error::UnknownVariable(name.into()))?;
    let same =
        v.base_type == ty || (enum_as_integer && ty == BaseType::Integer && v.base_type == BaseType::Enumeration);
    if !same {
        return Err(Error::WrongType { name: name.into(), actual: v.base_type, expected: ty });
    }
    Ok(v.vr)
}

/// Declares a version's instance configuration: the name, the version's own fields (the GUID
/// or token, the resource location), the interface and the two flags.
macro_rules! config {
    ($(#[$doc:meta])* $config:ident($iface:ty), $name_doc:literal { $($(#[$fdoc:meta])* $field:ident: $ty:ty,)* }) => {
        $(#[$doc])*
        #[derive(Clone, Debug)]
        pub struct $config {
            #[doc = $name_doc]
            pub name: String,
            $($(#[$fdoc])* pub $field: $ty,)*
            /// The interface to instantiate.
            pub interface: $iface,
            /// `visible`.
            pub visible: bool,
            /// `loggingOn`.
            pub logging_on: bool,
        }
    };
}
pub(crate) use config;

/// Declares an instance type (its component, name, interface, model description and what must
/// outlive it) and its `Debug`.
macro_rules! instance_type {
    ($(#[$doc:meta])* $name:ident($comp:ty, $iface:ty)) => {
        $(#[$doc])*
        pub struct $name {
            comp: $comp,
            name: String,
            interface: $iface,
            description: Option<std::sync::Arc<ModelDescription>>,
            // Keeps an unpacked FMU's directory (its resources) alive as long as the instance.
            _keep: Option<std::sync::Arc<dyn Send + Sync>>,
        }

        impl std::fmt::Debug for $name {
            fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
                f.debug_struct(stringify!($name))
                    .field("name", &self.name)
                    .field("interface", &self.interface)
                    .finish_non_exhaustive()
            }
        }
    };
}
pub(crate) use instance_type;

/// `instantiate` from a loaded library and a configuration: its strings checked for NUL bytes
/// (`token` and `resource` name the configuration's fields and what an error calls them), then
/// the component's `Instantiate`; NULL is an [`Error::Instantiate`] of `function(interface)`.
macro_rules! instantiate {
    (
        $(#[$doc:meta])* $lib:ty, $cfg:ty, $comp:ident,
        token: $token:ident $token_what:literal, resource: $res:ident $res_what:literal, function: $function:expr $(,)?
    ) => {
        $(#[$doc])*
        pub fn instantiate(lib: &std::sync::Arc<$lib>, cfg: &$cfg) -> Result<Self> {
            let name = cstring("the instance name", &cfg.name)?;
            let token = cstring($token_what, &cfg.$token)?;
            let resource = cfg.$res.as_deref().map(|u| cstring($res_what, u)).transpose()?;
            let args = $crate::ffi::Instantiate {
                name: &name,
                interface: cfg.interface,
                token: &token,
                resource: resource.as_deref(),
                visible: cfg.visible,
                logging_on: cfg.logging_on,
            };
            let comp = $comp::instantiate(lib, &args).map_err(|m| Error::Instantiate {
                function: ($function)(cfg.interface),
                instance: cfg.name.clone(),
                messages: Messages(m),
            })?;
            Ok(Self { comp, name: cfg.name.clone(), interface: cfg.interface, description: None, _keep: None })
        }
    };
}
pub(crate) use instantiate;

/// The methods of both instance types: construction helpers, accessors, the status check, access
/// by name, the debug logging, `GetString` and the FMU state calls but `GetFMUstate` into a new
/// state (whose refusal differs).
macro_rules! common {
    (
        $comp:ty, $iface:ty, ($fns:ty, $raw:ty), enum_as_integer: $enum_int:literal,
        $debug:ident, $get_string:ident, $get_state:ident, $set_state:ident, $free_state:ident,
        $size:ident, $serialize:ident, $deserialize:ident $(,)?
    ) => {
        /// Attach the model description, for access by name.
        pub fn with_description(mut self, md: std::sync::Arc<ModelDescription>) -> Self {
            self.description = Some(md);
            self
        }

        pub(crate) fn keep_alive(mut self, what: std::sync::Arc<dyn Send + Sync>) -> Self {
            self._keep = Some(what);
            self
        }

        /// The instance name.
        pub fn name(&self) -> &str {
            &self.name
        }

        /// The interface it was instantiated as.
        pub fn interface(&self) -> $iface {
            self.interface
        }

        /// The model description, if attached.
        pub fn description(&self) -> Option<&ModelDescription> {
            self.description.as_deref()
        }

        /// Every message the FMU logged for this instance (the last
        /// [`KEPT_MESSAGES`](crate::KEPT_MESSAGES)).
        pub fn messages(&self) -> Vec<Message> {
            self.comp.sink().all()
        }

        /// The low-level escape for tests of hostile call sequences: the resolved function table
        /// and the raw instance. Calling through them is `unsafe`: the caller must pass arguments
        /// the FMI standard allows or that the test means to be refused, and must never free the
        /// instance (this value does, on drop).
        pub fn raw(&self) -> (&$fns, $raw) {
            self.comp.raw()
        }

        fn check(&self, function: &'static str, before: usize, status: Status) -> Result<Status> {
            if status.is_success() {
                Ok(status)
            } else {
                Err(Error::Call {
                    function,
                    instance: self.name.clone(),
                    status,
                    messages: Messages(self.comp.sink().since(before)),
                })
            }
        }

        /// `f`, then the check of the status it returns beside its value.
        fn call_with<T>(&self, function: &'static str, f: impl FnOnce(&$comp) -> Result<(Status, T)>) -> Result<T> {
            let before = self.comp.sink().count();
            let (status, v) = f(&self.comp)?;
            self.check(function, before, status).map(|_| v)
        }

        fn call(&self, function: &'static str, f: impl FnOnce(&$comp) -> Result<Status>) -> Result<Status> {
            self.call_with(function, |c| f(c).map(|s| (s, s)))
        }

        /// The value reference of the variable `name`, checked to be of base type `ty`.
        pub fn vr(&self, name: &str, ty: BaseType) -> Result<u32> {
            $crate::instance::vr(self.description.as_deref(), name, ty, $enum_int)
        }

        /// The value references of `names`, each checked to be of base type `ty`.
        pub fn vrs(&self, names: &[&str], ty: BaseType) -> Result<Vec<u32>> {
            names.iter().map(|n| self.vr(n, ty)).collect()
        }

        #[doc = concat!("`", stringify!($debug), "` (no categories: all of them).")]
        pub fn set_debug_logging(&self, on: bool, categories: &[&str]) -> Result<Status> {
            let cats = categories.iter().map(|c| cstring("a log category", c)).collect::<Result<Vec<_>>>()?;
            self.call(stringify!($debug), |c| Ok(c.h().set_debug_logging(c.fns()?.$debug, on, &cats)))
        }

        #[doc = concat!("`", stringify!($get_string), "`, the strings copied.")]
        pub fn get_string(&self, vr: &[u32]) -> Result<Vec<String>> {
            let v = self.call_with(stringify!($get_string), |c| Ok(c.h().get_string(c.fns()?.$get_string, vr)))?;
            v.into_iter()
                .zip(vr)
                .map(|(s, &vr)| s.ok_or(Error::BadString { function: stringify!($get_string), vr }))
                .collect()
        }

        #[doc = concat!("`", stringify!($get_state), "` over `state` (in place).")]
        pub fn update_state(&self, state: &mut State) -> Result<Status> {
            self.call(stringify!($get_state), |c| c.h().update_state(c.fns()?.$get_state, state))
        }

        #[doc = concat!("`", stringify!($set_state), "`.")]
        pub fn set_state(&self, state: &State) -> Result<Status> {
            self.call(stringify!($set_state), |c| c.h().set_state(c.fns()?.$set_state, state))
        }

        #[doc = concat!("`", stringify!($free_state), "`.")]
        pub fn free_state(&self, state: State) -> Result<Status> {
            self.call(stringify!($free_state), |c| c.h().free_state(c.fns()?.$free_state, state))
        }

        #[doc = concat!("`", stringify!($size), "` and `", stringify!($serialize), "`: the state's bytes.")]
        pub fn serialize_state(&self, state: &State) -> Result<Vec<u8>> {
            self.call_with(stringify!($serialize), |c| {
                let f = c.fns()?;
                c.h().serialize(f.$size, f.$serialize, state)
            })
        }

        #[doc = concat!("`", stringify!($deserialize), "` into a new state.")]
        pub fn deserialize_state(&self, bytes: &[u8]) -> Result<State> {
            let s =
                self.call_with(stringify!($deserialize), |c| c.h().deserialize(c.fns()?.$deserialize, bytes, None))?;
            s.ok_or(Error::EmptyState)
        }
    };
}
pub(crate) use common;

/// Calls through [`Handle`](crate::ffi::Handle) whose C signature both versions share: each
/// entry is `method: kind table.function`, the kind one of `plain` (no arguments), `time`
/// (`SetTime`), `put` (reads `x`), `take` (writes `x`), `experiment` (tolerance, start and
/// stop), `completed` (`CompletedIntegratorStep`), `count` (a number), `forward` and `adjoint`
/// (the derivatives), the table `fns` or `me`.
macro_rules! calls {
    ($($name:ident: $kind:ident $table:ident.$f:ident;)*) => {
        $($crate::instance::calls!(@$kind $name $table $f);)*
    };
    (@plain $name:ident $table:ident $f:ident) => {
        #[doc = concat!("`", stringify!($f), "`.")]
        pub fn $name(&self) -> Result<Status> {
            self.call(stringify!($f), |c| Ok(c.h().plain(c.$table()?.$f)))
        }
    };
    (@time $name:ident $table:ident $f:ident) => {
        #[doc = concat!("`", stringify!($f), "`.")]
        pub fn $name(&self, t: f64) -> Result<Status> {
            self.call(stringify!($f), |c| Ok(c.h().set_time(c.$table()?.$f, t)))
        }
    };
    (@put $name:ident $table:ident $f:ident) => {
        #[doc = concat!("`", stringify!($f), "` (all of them, in the order of the model structure).")]
        pub fn $name(&self, x: &[f64]) -> Result<Status> {
            self.call(stringify!($f), |c| Ok(c.h().put(c.$table()?.$f, x)))
        }
    };
    (@take $name:ident $table:ident $f:ident) => {
        #[doc = concat!("`", stringify!($f), "` into `x`.")]
        pub fn $name(&self, x: &mut [f64]) -> Result<Status> {
            self.call(stringify!($f), |c| Ok(c.h().take(c.$table()?.$f, x)))
        }
    };
    (@experiment $name:ident $table:ident $f:ident) => {
        #[doc = concat!("`", stringify!($f), "`.")]
        pub fn $name(&self, tolerance: Option<f64>, start: f64, stop: Option<f64>) -> Result<Status> {
            self.call(stringify!($f), |c| Ok(c.h().experiment(c.$table()?.$f, tolerance, start, stop)))
        }
    };
    (@completed $name:ident $table:ident $f:ident) => {
        #[doc = concat!("`", stringify!($f), "`: (`enterEventMode`, `terminateSimulation`).")]
        pub fn $name(&self, no_set_fmu_state_prior: bool) -> Result<(bool, bool)> {
            self.call_with(stringify!($f), |c| {
                Ok(c.h().completed_integrator_step(c.$table()?.$f, no_set_fmu_state_prior))
            })
        }
    };
    (@count $name:ident $table:ident $f:ident) => {
        #[doc = concat!("`", stringify!($f), "`.")]
        pub fn $name(&self) -> Result<usize> {
            self.call_with(stringify!($f), |c| Ok(c.h().count(c.$table()?.$f)))
        }
    };
    (@forward $name:ident $table:ident $f:ident) => {
        $crate::instance::calls!(@derivative $name $table $f false
            "`out` (one per unknown) = ∂unknowns/∂knowns · `seed` (one per known).");
    };
    (@adjoint $name:ident $table:ident $f:ident) => {
        $crate::instance::calls!(@derivative $name $table $f true
            "`out` (one per known) = `seed`ᵀ (one per unknown) · ∂unknowns/∂knowns.");
    };
    (@derivative $name:ident $table:ident $f:ident $adjoint:literal $doc:literal) => {
        #[doc = concat!("`", stringify!($f), "`: ", $doc)]
        pub fn $name(&self, unknowns: &[u32], knowns: &[u32], seed: &[f64], out: &mut [f64]) -> Result<Status> {
            self.call(stringify!($f), |c| {
                c.h().derivative(stringify!($f), c.$table()?.$f, $adjoint, (unknowns, knowns), seed, out)
            })
        }
    };
}
pub(crate) use calls;

/// Typed getters and setters: `get / set: [type] GetFunction / SetFunction;`.
macro_rules! typed {
    ($($get:ident / $set:ident: [$t:ty] $fget:ident / $fset:ident;)*) => {$(
        #[doc = concat!("`", stringify!($fget), "` into `out` (one value per reference).")]
        pub fn $get(&self, vr: &[u32], out: &mut [$t]) -> Result<Status> {
            self.call(stringify!($fget), |c| c.h().get(stringify!($fget), c.fns()?.$fget, vr, out))
        }

        #[doc = concat!("`", stringify!($fset), "`.")]
        pub fn $set(&self, vr: &[u32], v: &[$t]) -> Result<Status> {
            self.call(stringify!($fset), |c| c.h().set(stringify!($fset), c.fns()?.$fset, vr, v))
        }
    )*};
}
pub(crate) use typed;

/// Access by name through typed getters and setters:
/// `get_by_name / set_by_name: get / set [type] BaseType = zero;`.
macro_rules! by_name {
    ($($gn:ident / $sn:ident: $get:ident / $set:ident [$t:ty] $bt:ident = $zero:expr;)*) => {$(
        #[doc = concat!("[`", stringify!($get), "`](Self::", stringify!($get), ") of the ", stringify!($bt), " variables `names`.")]
        pub fn $gn(&self, names: &[&str]) -> Result<Vec<$t>> {
            let vr = self.vrs(names, BaseType::$bt)?;
            let mut v = vec![$zero; vr.len()];
            self.$get(&vr, &mut v)?;
            Ok(v)
        }

        #[doc = concat!("[`", stringify!($set), "`](Self::", stringify!($set), ") of the ", stringify!($bt), " variables `names`.")]
        pub fn $sn(&self, names: &[&str], v: &[$t]) -> Result<Status> {
            let vr = self.vrs(names, BaseType::$bt)?;
            self.$set(&vr, v)
        }
    )*};
}
pub(crate) use by_name;
