"""Learners: ANN controllers, the (1+1)-online ES, social/encapsulated learning, the immune
learner and the single-controller baseline (docs/architecture.md, "Learners")."""
