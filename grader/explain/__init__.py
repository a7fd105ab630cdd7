"""Why a shader computes what it does: the lab's lighting as a family of models with the knobs
students turn (`model`), the knobs as mistakes with what they cost (`knobs`), and the search that
finds the one reproducing a student's outputs (`search`)."""
