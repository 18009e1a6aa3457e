"""Trials and batches of them: trial, sweep, executors, threshold table, transition runs."""
