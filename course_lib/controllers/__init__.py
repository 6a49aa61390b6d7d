"""Classical baselines: each exposes ``act(obs)`` like a learned policy, so ``course_lib.evaluate`` compares them on equal terms."""
