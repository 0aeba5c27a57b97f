"""Edge cases of the filter, the output decision and the two integrations that the larger tests do not pin down."""
