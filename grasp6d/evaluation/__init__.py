"""The paper's experiments beside its figures: the classifier's Table I (`classifier`), the
planning study (`planner_study`), the toy problem (`toy`), the demo on a fresh machine (`demo`),
shipping a model with its card (`model_card`), and the paper's own figures (`paper`)."""
