//! The compute device a run trains and evaluates on: `device:` in a config, `--device` on the
//! command line.
//!
//! `flex`, burn's CPU backend, is the default; the agents' hand-written ops (dense layers,
//! activations, the encoder's convolutions) run only there. `wgpu` (cargo feature `wgpu`) is
//! burn's GPU runtime: Vulkan, Metal or DX12, whichever the machine offers, or a CPU Vulkan
//! driver such as Mesa's lavapipe. There the agents fall back to burn's own ops
//! (`hwmrl_agents::tensor::is_flex`), which the agents' tests compare the hand-written ones
//! against.
//!
//! ```text
//! cargo build --release --features wgpu
//! hwmrl train --config configs/paper/hwm_128.yaml --device wgpu
//! ```

use std::panic::{catch_unwind, AssertUnwindSafe};

use burn::prelude::*;
use serde::{Deserialize, Serialize};

/// Which of burn's backends runs the networks.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum DeviceName {
    #[default]
    Flex,
    Wgpu,
}

#[derive(Debug, thiserror::Error)]
pub enum DeviceError {
    #[error(
        "device `wgpu`: this hwmrl was built without it (cargo build --release --features wgpu)"
    )]
    NotBuilt,
    #[error("device `wgpu`: no adapter came up ({0}); is a Vulkan driver installed (Debian: mesa-vulkan-drivers)?")]
    NoAdapter(String),
}

impl DeviceName {
    /// Whether this build has the backend.
    pub const fn built(self) -> bool {
        match self {
            DeviceName::Flex => true,
            DeviceName::Wgpu => cfg!(feature = "wgpu"),
        }
    }

    /// The device for inference (`.autodiff()` of it for training), checked by a first
    /// operation: burn's wgpu runtime starts lazily and panics when no adapter exists.
    pub fn open(self) -> Result<Device, DeviceError> {
        let device = match self {
            DeviceName::Flex => return Ok(Device::flex()),
            DeviceName::Wgpu => wgpu()?,
        };
        let probe = AssertUnwindSafe(|| Tensor::<1>::ones([1], &device).into_data());
        catch_unwind(probe).map_err(|panic| {
            let message = panic
                .downcast_ref::<String>()
                .cloned()
                .or_else(|| panic.downcast_ref::<&str>().map(|s| s.to_string()))
                .unwrap_or_else(|| "the runtime panicked".into());
            DeviceError::NoAdapter(message)
        })?;
        Ok(device)
    }
}

#[cfg(feature = "wgpu")]
fn wgpu() -> Result<Device, DeviceError> {
    Ok(Device::wgpu(burn::tensor::DeviceKind::DefaultDevice))
}

#[cfg(not(feature = "wgpu"))]
fn wgpu() -> Result<Device, DeviceError> {
    Err(DeviceError::NotBuilt)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::{to_yaml, Experiment};

    #[test]
    fn flex_is_the_default_and_is_not_written() {
        let exp = Experiment::default();
        assert_eq!(exp.device, DeviceName::Flex);
        assert!(!to_yaml(&exp).contains("device"));
        let wgpu = Experiment {
            device: DeviceName::Wgpu,
            ..Experiment::default()
        };
        assert!(to_yaml(&wgpu).contains("device: wgpu"));
        assert!(DeviceName::Flex.open().is_ok());
    }

    #[cfg(not(feature = "wgpu"))]
    #[test]
    fn wgpu_without_its_feature_is_an_error() {
        assert!(!DeviceName::Wgpu.built());
        assert!(matches!(
            DeviceName::Wgpu.open(),
            Err(DeviceError::NotBuilt)
        ));
    }
}
