"""Runs the pipeline (scenario -> forward -> sensors -> inverse -> comparison), writes figures,
tables, reports and datasets, holds the thresholds and the command-line interface. The only
package that imports forward, inverse and scenarios together."""
