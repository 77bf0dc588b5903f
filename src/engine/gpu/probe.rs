//! Test entry points: the WGSL generator and schemes on inputs the host chooses, for the
//! agreement checks of `swarmplc validate`.

use super::device::{compute_pipeline, probe_shape, Gpu};
use super::run::entry;
use super::shader::{binding_of, Params};
use crate::model::plan::Plan;
use crate::model::scheme::Scheme;
use anyhow::Result;

impl Gpu {
    /// Philox4x32-10 of each (counter, key) on the GPU.
    pub fn philox(&self, cases: &[([u32; 4], [u32; 2])]) -> Result<Vec<[u32; 4]>> {
        let words: Vec<u32> = cases.iter().flat_map(|(c, k)| c.iter().chain(k.iter()).copied()).collect();
        let p = Params { probe_cases: cases.len() as u32, ..Params::default() };
        let out = self.probe(&self.philox, p, &words, cases.len(), 4)?;
        Ok(out.chunks(4).map(|c| [c[0], c[1], c[2], c[3]]).collect())
    }

    /// conceal::predict_after of each (scheme, 1..=8 samples) on the GPU, with the model
    /// constants of `plan`; the cases name at most one user scheme (its program is compiled
    /// for the call).
    pub fn predict_after(&self, plan: &Plan, cases: &[(Scheme, Vec<f32>)]) -> Result<Vec<f32>> {
        let mut users = cases.iter().map(|c| c.0).filter(|s| s.program().is_some());
        let user = users.next();
        assert!(users.all(|s| Some(s) == user), "one user scheme per call");
        let mut words = Vec::with_capacity(cases.len() * 10);
        for (s, xs) in cases {
            assert!((1..=8).contains(&xs.len()), "1 to 8 samples per case");
            words.push(s.code() as u32);
            words.push(xs.len() as u32);
            words.extend((0..8).map(|q| xs.get(q).map_or(0, |x| x.to_bits())));
        }
        let mut p = Params::new(plan);
        p.probe_cases = cases.len() as u32;
        let user_pipeline = user.map(|u| compute_pipeline(&self.device, probe_shape(u), "conceal_probe", None));
        let out = self.probe(user_pipeline.as_ref().unwrap_or(&self.conceal), p, &words, cases.len(), 1)?;
        Ok(out.into_iter().map(f32::from_bits).collect())
    }

    fn probe(
        &self,
        pipeline: &wgpu::ComputePipeline,
        p: Params,
        input: &[u32],
        cases: usize,
        out_words: usize,
    ) -> Result<Vec<u32>> {
        let params = self.params_buffer(&p);
        let inp = self.storage("probe_in", 4 * input.len() as u64);
        self.queue.write_buffer(&inp, 0, bytemuck::cast_slice(input));
        let out = self.storage("probe_out", 4 * (cases * out_words) as u64);
        let group = self.device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("probe"),
            layout: &pipeline.get_bind_group_layout(0),
            entries: &[
                entry(binding_of("P"), &params),
                entry(binding_of("probe_in"), &inp),
                entry(binding_of("probe_out"), &out),
            ],
        });
        let mut enc = self.device.create_command_encoder(&Default::default());
        self.dispatch(&mut enc, pipeline, &group, &[], cases as u64);
        self.queue.submit([enc.finish()]);
        self.wait()?;
        let bytes = self.read(&out, 4 * (cases * out_words) as u64)?;
        Ok(bytemuck::cast_slice(&bytes)[..cases * out_words].to_vec())
    }
}
