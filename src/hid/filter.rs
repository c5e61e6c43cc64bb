//! WebHID device filters: what the page passes to
//! `navigator.hid.requestDevice({ filters })`
//! (WebHID, <https://wicg.github.io/webhid/#dom-hiddevicefilter>: each filter
//! has optional `vendorId`, `productId`, `usagePage`, `usage`; a device
//! matches a filter when every member present matches, and matches the list
//! when it matches any filter).

use serde::{Deserialize, Serialize};

/// One `HIDDeviceFilter`. Absent members match anything.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize, Default)]
#[serde(rename_all = "camelCase")]
pub struct HidDeviceFilter {
    /// USB vendor id.
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub vendor_id: Option<u16>,
    /// USB product id (WebHID requires `vendor_id` with it).
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub product_id: Option<u16>,
    /// HID usage page of a top-level collection (e.g. 0x01 Generic Desktop).
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub usage_page: Option<u16>,
    /// HID usage within the page (e.g. 0x05 Game Pad; WebHID requires `usage_page` with it).
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub usage: Option<u16>,
}

/// What a connected device reports about itself (`HIDDevice.vendorId`,
/// `productId` and its collections' usage pages and usages).
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "camelCase")]
pub struct HidDeviceInfo {
    /// USB vendor id.
    pub vendor_id: u16,
    /// USB product id.
    pub product_id: u16,
    /// `(usage page, usage)` of each top-level collection.
    #[serde(default)]
    pub collections: Vec<(u16, u16)>,
    /// The product name the device gives (informative).
    #[serde(default)]
    pub product_name: String,
}

impl HidDeviceFilter {
    /// A filter on vendor and product.
    pub const fn product(vendor_id: u16, product_id: u16) -> Self {
        Self {
            vendor_id: Some(vendor_id),
            product_id: Some(product_id),
            usage_page: None,
            usage: None,
        }
    }

    /// Whether `device` matches (the WebHID rule: every member present
    /// matches; usage members match when some collection has them).
    pub fn matches(&self, device: &HidDeviceInfo) -> bool {
        let id_ok = self.vendor_id.is_none_or(|v| v == device.vendor_id)
            && self.product_id.is_none_or(|p| p == device.product_id);
        let usage_ok = self.usage_page.is_none() && self.usage.is_none()
            || device.collections.iter().any(|&(page, usage)| {
                self.usage_page.is_none_or(|p| p == page) && self.usage.is_none_or(|u| u == usage)
            });
        id_ok && usage_ok
    }
}

/// Whether `device` matches any of `filters` (an empty list matches nothing,
/// as `requestDevice` would show no device).
pub fn matches_any(filters: &[HidDeviceFilter], device: &HidDeviceInfo) -> bool {
    filters.iter().any(|f| f.matches(device))
}

/// The filters as the JSON array `requestDevice` takes, e.g.
/// `[{"vendorId":1356,"productId":1476}]`.
pub fn filters_json(filters: &[HidDeviceFilter]) -> String {
    serde_json::to_string(filters).unwrap_or_else(|_| "[]".into())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn json_uses_webhid_member_names_and_omits_absent_ones() {
        let f = [
            HidDeviceFilter::product(0x054c, 0x05c4),
            HidDeviceFilter {
                usage_page: Some(0x01),
                usage: Some(0x05),
                ..Default::default()
            },
        ];
        // 0x054c = 1356, 0x05c4 = 1476.
        assert_eq!(
            filters_json(&f),
            r#"[{"vendorId":1356,"productId":1476},{"usagePage":1,"usage":5}]"#
        );
        let back: Vec<HidDeviceFilter> = serde_json::from_str(&filters_json(&f)).unwrap();
        assert_eq!(back, f);
    }

    #[test]
    fn matching_follows_the_webhid_rule() {
        let pad = HidDeviceInfo {
            vendor_id: 0x054c,
            product_id: 0x09cc,
            collections: vec![(0x01, 0x05)],
            product_name: "Wireless Controller".into(),
        };
        assert!(HidDeviceFilter::product(0x054c, 0x09cc).matches(&pad));
        assert!(!HidDeviceFilter::product(0x054c, 0x05c4).matches(&pad));
        let by_usage = HidDeviceFilter {
            usage_page: Some(0x01),
            usage: Some(0x05),
            ..Default::default()
        };
        assert!(by_usage.matches(&pad));
        let keyboard = HidDeviceFilter {
            usage_page: Some(0x01),
            usage: Some(0x06),
            ..Default::default()
        };
        assert!(!keyboard.matches(&pad));
        assert!(HidDeviceFilter::default().matches(&pad));
        assert!(!matches_any(&[], &pad));
    }
}
