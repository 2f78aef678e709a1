# Copyright 2026 The desk_ros authors
# SPDX-License-Identifier: Apache-2.0
