//! Segmentation metrics: confusion matrix, accuracy, mIoU, per-class IoU, precision/recall/F1, ECE
