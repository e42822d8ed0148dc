"""The paper's experiments run through the node graph, offline analyses and plots."""
