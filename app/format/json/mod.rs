//! Mistreevous JSON definitions: import with Mistreevous' validation rules and export in the shape its
//! MDSL-to-JSON conversion produces.
//!
//! A definition is one root node object or an array of root node objects (Mistreevous 4.3 accepts both).
//! Every node has `type`; composites carry `children`, decorators `child`; `action` / `condition` carry `call`
//! and `args`; `wait` a `duration`, `repeat` `iterations`, `retry` `attempts` (a number or `[min, max]`);
//! `lotto` `weights`; `branch` `ref`; `root` an optional `id`. Attributes `while` / `until` / `entry` / `exit` /
//! `step` are `{call, args}` objects, guards with an optional `succeedOnAbort`.
//!
//! Import errors carry a line and column: malformed JSON where serde_json stopped, structural errors at the
//! offending value, with the JSON path of the node in the message (`$[0].child.children[2]: ...`). Unknown
//! properties are ignored, as Mistreevous ignores them. Argument values are limited to what MDSL can write:
//! strings, numbers, booleans, `null` and `{"$": "name"}` property references.
//!
//! Export writes keys in the order Mistreevous' own MDSL-to-JSON conversion does (`type`, the node's own
//! properties, attributes, then `child` / `children`), always with `args` on calls and `succeedOnAbort` on
//! guards, so `mdsl -> json -> mdsl` gives the same tree.

mod export;
mod import;
mod spans;

pub use export::{export, export_string};
pub use import::import;
