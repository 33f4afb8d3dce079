"""The models (docs/architecture.md §1, §3–§5): the scenario schemas of the numerical
and the HIL diagram with their scenario-to-parameters maps, the contact unit, and the
builders of the two diagrams."""
