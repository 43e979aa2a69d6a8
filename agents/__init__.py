"""Learners: ANN controllers, the (1+1)-online ES, social/encapsulated learning (DESIGN.md §6)."""
