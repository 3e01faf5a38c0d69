"""The learners: a linear policy on pooled pixels trained by CEM (numpy only) and the
stable-baselines3 VecEnv (needs the ``sb3`` extra). They validate on :mod:`linefollow.evaluation`
and never import :mod:`linefollow.benchmark`, which sits above them (its loaders read their saved
policies)."""
