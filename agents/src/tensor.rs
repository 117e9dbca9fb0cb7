//! Moving data between hwmrl's CPU buffers and burn tensors.

use burn::module::Module;
use burn::prelude::*;
use hwmrl_envs::{Buffer, ObsBatch};

/// Field `index` of a batch as a `[batch, row_len]` f32 tensor, values multiplied by `scale`
/// (e.g. 1/255 for u8 images). One conversion pass over the contiguous buffer.
pub fn field_tensor(obs: &ObsBatch, index: usize, scale: f32, device: &Device) -> Tensor<2> {
    let n = obs.row_lens[index];
    let values: Vec<f32> = match &obs.fields[index] {
        Buffer::F32(v) if scale == 1.0 => v.clone(),
        Buffer::F32(v) => v.iter().map(|&x| x * scale).collect(),
        Buffer::U8(v) => v.iter().map(|&x| x as f32 * scale).collect(),
        Buffer::U16(v) => v.iter().map(|&x| x as f32 * scale).collect(),
    };
    Tensor::from_data(TensorData::new(values, [obs.batch, n]), device)
}

/// All f32 fields of a batch side by side: `[batch, Σ row_len]` (the input of flat agents).
pub fn concat_f32_fields(obs: &ObsBatch, device: &Device) -> Tensor<2> {
    let parts: Vec<Tensor<2>> = (0..obs.fields.len())
        .filter(|&i| matches!(obs.fields[i], Buffer::F32(_)))
        .map(|i| field_tensor(obs, i, 1.0, device))
        .collect();
    Tensor::cat(parts, 1)
}

/// A tensor's values in row-major order.
pub fn to_vec<const D: usize>(t: Tensor<D>) -> Vec<f32> {
    t.into_data()
        .convert::<f32>()
        .try_into_vec::<f32>()
        .expect("f32 tensor")
}

pub fn int_tensor(values: &[usize], device: &Device) -> Tensor<1, Int> {
    let v: Vec<i64> = values.iter().map(|&x| x as i64).collect();
    Tensor::from_data(TensorData::new(v, [values.len()]), device)
}

pub fn float_tensor(values: Vec<f32>, device: &Device) -> Tensor<1> {
    let n = values.len();
    Tensor::from_data(TensorData::new(values, [n]), device)
}

/// 1.0 where `mask` is true.
pub fn mask_tensor(mask: &[bool], device: &Device) -> Tensor<1> {
    float_tensor(mask.iter().map(|&m| m as u8 as f32).collect(), device)
}

/// The device a module's parameters live on.
pub fn device_of<M: Module>(module: &M) -> Device {
    module
        .devices()
        .into_iter()
        .next()
        .expect("module has parameters")
}

/// A `[rows, cols]` tensor of row-major `values`.
pub fn tensor2(values: Vec<f32>, rows: usize, cols: usize, device: &Device) -> Tensor<2> {
    Tensor::from_data(TensorData::new(values, [rows, cols]), device)
}

/// Whether `device` is flex (or autodiff over flex): the backend the project's own ops
/// ([`crate::dense`], [`crate::activation`], [`crate::conv`]) are written for. On any other
/// device they fall back to burn's ops.
pub fn is_flex(device: &Device) -> bool {
    use burn::backend::DispatchDevice;
    match device.as_dispatch() {
        DispatchDevice::Flex(_) => true,
        DispatchDevice::Autodiff(inner) => {
            matches!(inner.clone().inner(), DispatchDevice::Flex(_))
        }
        #[allow(unreachable_patterns)]
        _ => false,
    }
}
