# Command-line tools: experiments, data sets, training, evaluation and plots.
