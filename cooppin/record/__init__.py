"""Run records (timeseries.csv + summary.json) and the metrics (101)-(103)."""

from cooppin.record.check import check_record
from cooppin.record.compare import compare_records
from cooppin.record.metrics import performance_indices, trapezoid
from cooppin.record.record import SUMMARY, TIMESERIES, Record, column_names, load_record, write_record

__all__ = ["Record", "SUMMARY", "TIMESERIES", "check_record", "column_names", "compare_records", "load_record",
           "performance_indices", "trapezoid", "write_record"]
