# metrics.csv and eval.csv in the run folder.
backends: [csv]
