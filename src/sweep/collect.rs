//! `rbcflow sweep --collect`: the points' classifications as one table.
