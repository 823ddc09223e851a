# Recipe of the embedded default sequence (mavcore.synth.default_sequence()): rendered
# once into the cache folder (~/.cache/mavcore/synth, or $MAVCORE_CACHE) and reused.
# Any SynthConfig field may be set here; changing one renders a new sequence.
preset: xyz
seed: 0
n_frames: 300
kinect_noise: true
