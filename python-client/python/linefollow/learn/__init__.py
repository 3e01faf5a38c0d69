"""The learners: a linear policy on pooled pixels trained by CEM (numpy only) and the
stable-baselines3 VecEnv (needs the ``sb3`` extra). The benchmark imports these; they never
import the benchmark."""
