//! `<default>` classes: declaring them (nested, `class` and `childclass`) and looking an
//! attribute up through an element's class chain.

use super::*;

impl<'e> Builder<'e> {
    pub(super) fn defaults(&mut self, d: &'e El, parent: Option<&str>) -> Result<()> {
        let name = match (parent, d.value("class")) {
            (None, _) => "main".to_string(),
            (Some(_), Some(c)) => c.to_string(),
            (Some(_), None) => {
                return Err(self.err(
                    d.at,
                    "<default>",
                    "a nested <default> has no class attribute",
                    "give it one: <default class=\"arm\">",
                ))
            }
        };
        if parent.is_some() {
            if let Some(first) = self.classes.get(&name) {
                let line = LineIndex::new(&self.files[first.at.file].text).locate(first.at.offset).line;
                return Err(self.err(
                    d.at,
                    format!("<default class=\"{name}\">"),
                    format!("class \"{name}\" is defined twice (first at line {line})"),
                    "give every default class a unique name",
                ));
            }
            self.classes
                .insert(name.clone(), Class { parent: parent.map(str::to_string), elems: HashMap::new(), at: d.at });
        }
        for c in &d.children {
            if c.tag == "default" {
                self.defaults(c, Some(&name))?;
            } else if let Some(class) = self.classes.get_mut(&name) {
                class.elems.entry(c.tag.as_str()).or_default().extend(c.attrs.iter());
            }
        }
        Ok(())
    }

    /// The class an element uses: its own `class`, else the inherited `childclass`, else main.
    pub(super) fn item(&self, el: &'e El, childclass: Option<&'e str>) -> Result<Item<'e>> {
        let class = match el.attr("class") {
            Some(a) => a.value.as_str(),
            None => childclass.unwrap_or("main"),
        };
        if !self.classes.contains_key(class) {
            let at = el.attr("class").map_or(el.at, |a| a.at);
            let element = match el.value("name") {
                Some(n) => format!("{} \"{n}\"", el.tag),
                None => format!("<{}>", el.tag),
            };
            return Err(self.err(
                at,
                element,
                format!("class \"{class}\" is not defined"),
                "define it in <default> (<default class=\"...\">) or correct the name",
            ));
        }
        Ok(Item { el, class })
    }

    /// An attribute of an item: its own, else from its class and the class's parents.
    pub(super) fn get(&self, item: Item<'e>, name: &str) -> Option<&'e Attr> {
        if let Some(a) = item.el.attr(name) {
            return Some(a);
        }
        let mut class = Some(item.class);
        let mut hops = 0;
        while let Some(c) = class {
            let k = self.classes.get(c)?;
            if let Some(a) = k.elems.get(item.el.tag.as_str()).and_then(|v| v.iter().rev().find(|a| a.name == name)) {
                return Some(a);
            }
            class = k.parent.as_deref();
            hops += 1;
            if hops > self.classes.len() {
                return None;
            }
        }
        None
    }
}
