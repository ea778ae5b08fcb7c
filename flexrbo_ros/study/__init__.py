"""Studies that put the model beside the paper's printed numbers (pure library code:
they return data, and render it as markdown for the docs)."""
