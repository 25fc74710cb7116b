//! `[[controller]] type = "open_loop"`: no compensation, `u = 0` (it takes no field).

use super::EmptyRaw;
use super::controller::{Controllers, SKIP};
use crate::scenario::ControllerKind;
use crate::scenario::source::{FieldPath, ScenarioError};
use toml::Spanned;
use toml::de::DeValue;

pub(super) fn parse(
    cx: &Controllers<'_, '_, '_>,
    cp: &FieldPath,
    item: &Spanned<DeValue<'_>>,
) -> Result<ControllerKind, ScenarioError> {
    let _: EmptyRaw = cx.ck.doc.section(cp, item, SKIP)?;
    Ok(ControllerKind::OpenLoop)
}
