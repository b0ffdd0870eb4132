"""The batch run: many recordings -> drops.csv, in parallel, cached, into a results folder swapped in whole."""
