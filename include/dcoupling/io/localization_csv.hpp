#pragma once
/// File formats of range-only localization (docs/localization.md):
///   anchors  `anchor_id,x,y[,z]`
///   ranges   `t,epoch,anchor_id,tag_id,range[,gt_x,gt_y[,gt_z]]`, one range per row,
///            epoch and tag_id optional (without epoch, rows with equal t form an epoch)
///   bias     `anchor_id,tag_id,bias[,n,mad]`: `dcoupling calibrate` writes all five, the
///            reader needs the first three
///   weights  `anchor_id,sigma` (range standard deviation per anchor)
/// Every reader looks columns up by header name (any order, extra columns ignored) and
/// reports bad input as an InputError "FILE:LINE:COL: column: expected ..., got ...".
/// One include for all of them: anchor_tables.hpp (anchors, bias, weights, anchor ranges,
/// ids), ranges_reader.hpp (the ranges stream, bad-row policy), epoch_assembler.hpp (epochs
/// and windows).
#include "dcoupling/io/anchor_tables.hpp"
#include "dcoupling/io/epoch_assembler.hpp"
#include "dcoupling/io/ranges_reader.hpp"
